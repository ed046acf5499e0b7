"""The physics core shared by the twin and the executor (pybullet)."""
