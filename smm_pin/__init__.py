"""smm_pin: self-motion manifolds of redundant robots, on any URDF robot through Pinocchio.

The public names below are imported lazily (PEP 562): ``import smm_pin`` costs
almost nothing, and ``smm_pin.build_atlas`` imports the atlas (and SciPy) only
when first used, so a command line that needs only the robot does not pay for
scikit-learn, Matplotlib or Meshcat.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

#: Public name → the submodule that defines it.
_LAZY: dict[str, str] = {
    "AxisTask": "tasks",
    "BatchKinematics": "batch_kinematics",
    "BatchTask": "batch_kinematics",
    "CollisionModel": "collision",
    "ComponentTopology": "topology",
    "DHRow": "dh",
    "Dh5Plugin": "sweep",
    "FrameNotFound": "exceptions",
    "InvalidParameter": "exceptions",
    "InvalidTarget": "exceptions",
    "MalformedUrdf": "exceptions",
    "ManifoldSet": "manifold",
    "NoPluginForRobot": "exceptions",
    "NotRedundant": "exceptions",
    "Obstacle": "collision",
    "PathComparison": "path_compare",
    "PathNotFound": "exceptions",
    "PoseTask": "tasks",
    "PositionTask": "tasks",
    "Projection": "newton",
    "ResultFileError": "exceptions",
    "Robot": "robot",
    "RobotFileNotFound": "exceptions",
    "Scene": "collision",
    "SceneError": "exceptions",
    "SingularConfiguration": "exceptions",
    "SmmError": "exceptions",
    "SsikPlugin": "sweep",
    "SweepPlugin": "sweep",
    "Task": "tasks",
    "TopologyReport": "topology",
    "UnknownRobot": "exceptions",
    "UnsupportedJoint": "exceptions",
    "all_components": "atlas",
    "build_atlas": "atlas",
    "cellular_automata": "ca",
    "compare_paths": "path_compare",
    "component_topology": "topology",
    "dh_to_urdf": "dh",
    "dh_transform": "dh",
    "find_plugin": "sweep",
    "known_robots": "robot",
    "load_dh_table": "dh",
    "load_robot": "robot",
    "load_scene": "collision",
    "make_task": "tasks",
    "plugins": "sweep",
    "project": "newton",
    "register_plugin": "sweep",
    "self_motion_path": "path",
    "task_from_dict": "tasks",
    "wrap": "angles",
    "wrap_to_pi": "angles",
    "wrapped_delta": "angles",
    "wrapped_distance": "angles",
}

__all__ = [
    "AxisTask",
    "BatchKinematics",
    "BatchTask",
    "CollisionModel",
    "ComponentTopology",
    "DHRow",
    "Dh5Plugin",
    "FrameNotFound",
    "InvalidParameter",
    "InvalidTarget",
    "MalformedUrdf",
    "ManifoldSet",
    "NoPluginForRobot",
    "NotRedundant",
    "Obstacle",
    "PathComparison",
    "PathNotFound",
    "PoseTask",
    "PositionTask",
    "Projection",
    "ResultFileError",
    "Robot",
    "RobotFileNotFound",
    "Scene",
    "SceneError",
    "SingularConfiguration",
    "SmmError",
    "SsikPlugin",
    "SweepPlugin",
    "Task",
    "TopologyReport",
    "UnknownRobot",
    "UnsupportedJoint",
    "__version__",
    "all_components",
    "build_atlas",
    "cellular_automata",
    "compare_paths",
    "component_topology",
    "dh_to_urdf",
    "dh_transform",
    "find_plugin",
    "known_robots",
    "load_dh_table",
    "load_robot",
    "load_scene",
    "make_task",
    "plugins",
    "project",
    "register_plugin",
    "self_motion_path",
    "task_from_dict",
    "wrap",
    "wrap_to_pi",
    "wrapped_delta",
    "wrapped_distance",
]


def __getattr__(name: str) -> Any:
    """Import the submodule that defines ``name`` on first use (PEP 562)."""
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'smm_pin' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


if TYPE_CHECKING:  # pragma: no cover - for type checkers and IDEs only
    from .angles import wrap, wrap_to_pi, wrapped_delta, wrapped_distance
    from .atlas import all_components, build_atlas
    from .batch_kinematics import BatchKinematics, BatchTask
    from .ca import cellular_automata
    from .collision import CollisionModel, Obstacle, Scene, load_scene
    from .dh import DHRow, dh_to_urdf, dh_transform, load_dh_table
    from .exceptions import (
        FrameNotFound,
        InvalidParameter,
        InvalidTarget,
        MalformedUrdf,
        NoPluginForRobot,
        NotRedundant,
        PathNotFound,
        ResultFileError,
        RobotFileNotFound,
        SceneError,
        SingularConfiguration,
        SmmError,
        UnknownRobot,
        UnsupportedJoint,
    )
    from .manifold import ManifoldSet
    from .newton import Projection, project
    from .path import self_motion_path
    from .path_compare import PathComparison, compare_paths
    from .topology import ComponentTopology, TopologyReport, component_topology
    from .robot import Robot, known_robots, load_robot
    from .sweep import Dh5Plugin, SsikPlugin, SweepPlugin, find_plugin, plugins, register_plugin
    from .tasks import AxisTask, PoseTask, PositionTask, Task, make_task, task_from_dict
