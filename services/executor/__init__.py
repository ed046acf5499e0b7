"""The executor service: a pybullet Franka Panda, the scene of a task, and the skills that move objects.

Layout: ``arm`` (the Panda: IK with restarts, Cartesian and joint moves, gripper), ``skills/``
(push, grasp, moveto, release over a World and an Arm), ``driver`` (the backend seam: simulation
now, a real arm later), ``episodes`` (live episodes, idempotent steps, locks), ``settings`` and
``app`` (the HTTP routes).
"""
