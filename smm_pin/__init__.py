"""smm_pin: self-motion manifolds of redundant robots, on any URDF robot through Pinocchio."""

from .angles import wrap, wrap_to_pi, wrapped_delta, wrapped_distance
from .atlas import all_components, build_atlas
from .batch_kinematics import BatchKinematics, BatchTask
from .ca import cellular_automata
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
    SingularConfiguration,
    SmmError,
    UnknownRobot,
    UnsupportedJoint,
)
from .manifold import ManifoldSet
from .newton import Projection, project
from .path import self_motion_path
from .path_compare import PathComparison, compare_paths
from .robot import Robot, known_robots, load_robot
from .sweep import Dh5Plugin, SsikPlugin, SweepPlugin, find_plugin, plugins, register_plugin
from .tasks import AxisTask, PoseTask, PositionTask, Task, make_task, task_from_dict

__version__ = "0.1.0"

__all__ = [
    "AxisTask",
    "BatchKinematics",
    "BatchTask",
    "DHRow",
    "Dh5Plugin",
    "FrameNotFound",
    "InvalidParameter",
    "InvalidTarget",
    "MalformedUrdf",
    "ManifoldSet",
    "NoPluginForRobot",
    "NotRedundant",
    "PathComparison",
    "PathNotFound",
    "PoseTask",
    "PositionTask",
    "Projection",
    "ResultFileError",
    "Robot",
    "RobotFileNotFound",
    "SingularConfiguration",
    "SmmError",
    "SsikPlugin",
    "SweepPlugin",
    "Task",
    "UnknownRobot",
    "UnsupportedJoint",
    "__version__",
    "all_components",
    "build_atlas",
    "cellular_automata",
    "compare_paths",
    "dh_to_urdf",
    "dh_transform",
    "find_plugin",
    "known_robots",
    "load_dh_table",
    "load_robot",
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
