"""Kinematics, the ground floor above errors and checks: URDF → Pinocchio, tasks, projection.

- :mod:`.robot` — :class:`~smm_pin.kinematics.robot.Robot`: a URDF loaded into Pinocchio
  (its joints, limits, periodic joints and tool frame), and :func:`load_robot`.
- :mod:`.urdf` — URDF text rewriting (locked joints) before Pinocchio reads it.
- :mod:`.dh` — DH tables to URDF (the paper's 5-DOF arm is generated from its table).
- :mod:`.tasks` — tasks: the residual f(q) and Jacobian J(q) of a position, pose or axis task.
- :mod:`.batch` / :mod:`.batch_task` — forward kinematics, Jacobians and task residuals of
  many configurations at once, in NumPy, and batched Newton projection.
- :mod:`.newton` — Newton projection of one configuration onto a task's manifold.
- :mod:`.angles` — angle wrap-around: −π and π are the same.

Nothing is imported here: import the module you need (the public names are also
on :mod:`smm_pin` itself).
"""
