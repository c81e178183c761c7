"""Motions that use the manifolds: self-motion paths and their comparison.

- :mod:`.graph` — the neighbour graph a path runs on, and densification on the manifold.
- :mod:`.path` — a shortest self-motion between two configurations, or a closed loop.
- :mod:`.path_compare` — two paths (say, analytic and numeric) side by side.

Nothing is imported here: import the module you need.
"""
