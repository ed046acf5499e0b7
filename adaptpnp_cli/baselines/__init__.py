"""Baselines of the paper's Table II measured on our benchmark (``adaptpnp bench --method mppi|keypoint``).

- :mod:`.mppi`: the MPC row, MPPI over end-effector pokes with the twin's pybullet worlds as its model.
- :mod:`.keypoint`: the MOKA row, the planner's plan with 2D-keypoint sub-goals and no reflection.

See docs/baselines.md.
"""
