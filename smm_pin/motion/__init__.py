"""Motions that use the manifolds: self-motion paths, their comparison, tool-path planning.

- :mod:`.graph` — the neighbour graph a path runs on, and densification on the manifold.
- :mod:`.path` — a shortest self-motion between two configurations, or a closed loop.
- :mod:`.path_compare` — two paths (say, analytic and numeric) side by side.
- :mod:`.plan` — a least-cost joint path along a tool path over every component.
- :mod:`.toolpath` — tool-path CSV files.
- :mod:`.steps` — the step bounds (max_step, and velocity limits × the path's times).
- :mod:`.baseline` — the local pseudo-inverse tracker a plan is compared with.
- :mod:`.plan_file` — a plan as a result file (``PLAN.npz``).

Nothing is imported here: import the module you need.
"""
