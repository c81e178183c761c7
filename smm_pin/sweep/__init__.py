"""The analytic sweep (paper §3): closed-form IK plugins, the driver, refinement.

- :func:`sweep` — the method: grid the swept joints, solve every branch, cluster.
- :class:`SweepPlugin`, :func:`register_plugin`, :func:`find_plugin`,
  :func:`plugins` — the plugin API for another arm's closed form.
- :class:`Dh5Plugin` — the paper's 5-DOF arm (q4, q5 swept, four branches),
  registered on import.
- :class:`SsikPlugin` — 7-DOF arms solved by the optional library ssik (Panda,
  FR3, iiwa, …; pose and axis tasks), registered on import, active when ssik
  is installed (``pip install 'smm_pin[analytic]'``).
"""

from .dh5 import Dh5Plugin
from .driver import sweep
from .plugin import (
    GridSolutions,
    Solutions,
    SweepPlugin,
    find_plugin,
    plugins,
    register_plugin,
    unregister_plugin,
)
from .ssik.plugin import SsikPlugin

register_plugin(Dh5Plugin())
register_plugin(SsikPlugin())

__all__ = [
    "Dh5Plugin",
    "GridSolutions",
    "Solutions",
    "SsikPlugin",
    "SweepPlugin",
    "find_plugin",
    "plugins",
    "register_plugin",
    "sweep",
    "unregister_plugin",
]
