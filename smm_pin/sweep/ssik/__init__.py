"""The analytic sweep of 7-DOF arms through the closed-form library ssik.

- :mod:`.plugin` — :class:`~smm_pin.sweep.ssik.plugin.SsikPlugin`: the registered entry.
- :mod:`.bound` — :class:`~smm_pin.sweep.ssik.bound.BoundSweep`: the sweep of one pose or axis task.
- :mod:`.arms` — which arms ssik models, and whether it is installed.
- :mod:`.limits` — joint-limit crossings along a swept coordinate, by bisection.
- :mod:`.gaps` — folds and gaps between swept samples, and the junctions across them.
- :mod:`.spin` — the spin-free product grid of axis tasks whose axis is the last joint's.

Nothing is imported here (ssik is optional): import the module you need.
"""
