"""Seeing self-motions: Meshcat scenes, standalone HTML animations, a loopback viewer, plots.

- :mod:`smm_pin.viz.scene`: robot visuals (URDF primitives, embedded meshes) as Meshcat objects;
- :mod:`smm_pin.viz.html`: a standalone page that replays the Meshcat commands, no server;
- :mod:`smm_pin.viz.server`: serve that page on 127.0.0.1 only;
- :mod:`smm_pin.viz.plot`: matplotlib projections of manifold sets (paper Fig. 6);
- :mod:`smm_pin.viz.plan_html`: the page that plays a plan along its tool path;
- :mod:`smm_pin.viz.plan_plot`: a plan's joint trajectories.

The submodules are imported on first use (PEP 562), so ``import smm_pin.viz``
loads neither Matplotlib nor Meshcat.
"""

import importlib
from types import ModuleType

__all__ = ["html", "plan_html", "plan_plot", "plot", "scene", "server"]


def __getattr__(name: str) -> ModuleType:
    """Import the submodule ``name`` on first use."""
    if name not in __all__:
        raise AttributeError(f"module 'smm_pin.viz' has no attribute {name!r}")
    return importlib.import_module(f".{name}", __name__)
