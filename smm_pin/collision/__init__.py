"""Collision models: robot self-collision and scene obstacles, checked with coal.

- :mod:`~smm_pin.collision.scene`: obstacles from YAML scene files (:func:`load_scene`).
- :mod:`~smm_pin.collision.pairs`: which geometry pairs are checked (SRDF, adjacency).
- :mod:`~smm_pin.collision.kinematics`: batched placements of every joint.
- :mod:`~smm_pin.collision.bounds`: bounding (and inner) capsules, segment distances.
- :mod:`~smm_pin.collision.prune`: per-pair distance brackets over a block, in NumPy.
- :mod:`~smm_pin.collision.exact`: coal on the pairs the brackets leave open.
- :mod:`~smm_pin.collision.direct`: a few configurations without the NumPy pass.
- :mod:`~smm_pin.collision.model`: :class:`CollisionModel` (``is_free``, ``distance``).
"""

from __future__ import annotations

from .model import CollisionModel
from .scene import SHAPES, Obstacle, Scene, load_scene, scene_from_dict

__all__ = ["CollisionModel", "Obstacle", "SHAPES", "Scene", "load_scene", "scene_from_dict"]
