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
    "AxisTask": "kinematics.tasks",
    "BatchKinematics": "kinematics.batch",
    "BatchTask": "kinematics.batch_task",
    "CollisionModel": "collision",
    "ComponentTopology": "topology",
    "DHRow": "kinematics.dh",
    "Dh5Plugin": "sweep",
    "FrameNotFound": "exceptions",
    "InvalidParameter": "exceptions",
    "InvalidTarget": "exceptions",
    "MalformedUrdf": "exceptions",
    "ManifoldSet": "manifold",
    "ManifoldTooLarge": "exceptions",
    "NoPluginForRobot": "exceptions",
    "NotRedundant": "exceptions",
    "Obstacle": "collision",
    "PathComparison": "motion.path_compare",
    "PathNotFound": "exceptions",
    "PlanResult": "motion.plan",
    "PoseTask": "kinematics.tasks",
    "PositionTask": "kinematics.tasks",
    "Projection": "kinematics.newton",
    "ResultFileError": "exceptions",
    "Robot": "kinematics.robot",
    "RobotFileNotFound": "exceptions",
    "Scene": "collision",
    "SceneError": "exceptions",
    "SingularConfiguration": "exceptions",
    "SmmError": "exceptions",
    "SsikPlugin": "sweep",
    "SweepPlugin": "sweep",
    "Task": "kinematics.tasks",
    "ToolPath": "motion.toolpath",
    "ToolPathError": "exceptions",
    "TopologyReport": "topology",
    "TrackerResult": "motion.baseline",
    "UnknownRobot": "exceptions",
    "UnsupportedJoint": "exceptions",
    "all_components": "atlas",
    "build_atlas": "atlas",
    "cellular_automata": "ca",
    "compare_paths": "motion.path_compare",
    "component_topology": "topology",
    "dh_to_urdf": "kinematics.dh",
    "dh_transform": "kinematics.dh",
    "find_plugin": "sweep",
    "known_robots": "kinematics.catalog",
    "load_dh_table": "kinematics.dh",
    "load_robot": "kinematics.catalog",
    "load_scene": "collision",
    "make_task": "kinematics.tasks",
    "plan": "motion.plan",
    "plugins": "sweep",
    "project": "kinematics.newton",
    "read_tool_path": "motion.toolpath",
    "register_plugin": "sweep",
    "self_motion_path": "motion.path",
    "task_from_dict": "kinematics.tasks",
    "wrap": "kinematics.angles",
    "wrap_to_pi": "kinematics.angles",
    "wrapped_delta": "kinematics.angles",
    "wrapped_distance": "kinematics.angles",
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
    "ManifoldTooLarge",
    "NoPluginForRobot",
    "NotRedundant",
    "Obstacle",
    "PathComparison",
    "PathNotFound",
    "PlanResult",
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
    "ToolPath",
    "ToolPathError",
    "TopologyReport",
    "TrackerResult",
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
    "plan",
    "plugins",
    "project",
    "read_tool_path",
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
    from .atlas import all_components, build_atlas
    from .ca import cellular_automata
    from .collision import CollisionModel, Obstacle, Scene, load_scene
    from .exceptions import (
        FrameNotFound,
        InvalidParameter,
        InvalidTarget,
        MalformedUrdf,
        ManifoldTooLarge,
        NoPluginForRobot,
        NotRedundant,
        PathNotFound,
        ResultFileError,
        RobotFileNotFound,
        SceneError,
        SingularConfiguration,
        SmmError,
        ToolPathError,
        UnknownRobot,
        UnsupportedJoint,
    )
    from .kinematics.angles import wrap, wrap_to_pi, wrapped_delta, wrapped_distance
    from .kinematics.batch import BatchKinematics
    from .kinematics.batch_task import BatchTask
    from .kinematics.catalog import known_robots, load_robot
    from .kinematics.dh import DHRow, dh_to_urdf, dh_transform, load_dh_table
    from .kinematics.newton import Projection, project
    from .kinematics.robot import Robot
    from .kinematics.tasks import AxisTask, PoseTask, PositionTask, Task, make_task, task_from_dict
    from .manifold import ManifoldSet
    from .motion.baseline import TrackerResult
    from .motion.path import self_motion_path
    from .motion.path_compare import PathComparison, compare_paths
    from .motion.plan import PlanResult, plan
    from .motion.toolpath import ToolPath, read_tool_path
    from .sweep import Dh5Plugin, SsikPlugin, SweepPlugin, find_plugin, plugins, register_plugin
    from .topology import ComponentTopology, TopologyReport, component_topology
