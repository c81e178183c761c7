"""Seeing self-motions: Meshcat scenes, standalone HTML animations, a loopback viewer, plots.

- :mod:`smm_pin.viz.scene`: robot visuals (URDF primitives, embedded meshes) as Meshcat objects;
- :mod:`smm_pin.viz.html`: a standalone page that replays the Meshcat commands, no server;
- :mod:`smm_pin.viz.server`: serve that page on 127.0.0.1 only;
- :mod:`smm_pin.viz.plot`: matplotlib projections of manifold sets (paper Fig. 6).
"""

__all__ = ["html", "plot", "scene", "server"]
