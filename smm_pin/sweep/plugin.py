"""The sweep plugin API: closed-form inverse kinematics of one arm, all branches.

The analytic sweep (paper §3, its ref. [10]) grids the r redundant ("swept")
joints and solves the other joints in closed form. The closed form is specific
to an arm, so it lives in a plugin: a subclass of :class:`SweepPlugin`
registered with :func:`register_plugin`. The driver (:func:`smm_pin.sweep.sweep`)
does everything else: the grid, chunking, joint limits, clustering, refinement.

A plugin states

- which joints it sweeps (:attr:`SweepPlugin.swept`, indices in joint order),
- how many IK branches a grid cell has (:attr:`SweepPlugin.n_branches`),
- its *folds*: each margin function ``m_k(swept) ≥ 0`` that a solution needs
  (a radicand, ``1 − cos²``) and the branch pairs that meet where ``m_k = 0``
  (the two signs of a square root). The grid clustering glues those branches
  in cells next to a fold, the refinement samples the fold itself.

and implements :meth:`SweepPlugin.forward` (the task map in closed form) and
:meth:`SweepPlugin.solve` (all branches at a block of swept values). It
recognises its robot *by kinematics*: :meth:`SweepPlugin.matches` compares the
robot's Pinocchio forward kinematics at fixed configurations with
:meth:`forward`, so the same arm loaded from any URDF path matches.

Example, a plugin for another arm::

    class MyArm(SweepPlugin):
        name = "myarm"
        n_joints = 4
        swept = (2, 3)
        n_branches = 2
        folds = (((0, 1),),)          # margin 0: branches 0 and 1 meet
        def forward(self, q): ...     # (P, 4) -> (P, 3) positions [m]
        def solve(self, target, params): ...  # -> Solutions
    register_plugin(MyArm())
"""

from __future__ import annotations

import weakref
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import numpy as np
from numpy.typing import NDArray

from ..exceptions import InvalidParameter

if TYPE_CHECKING:  # pragma: no cover
    from ..kinematics.robot import Robot

__all__ = [
    "GridSolutions",
    "Solutions",
    "SweepPlugin",
    "find_plugin",
    "plugins",
    "register_plugin",
    "unregister_plugin",
]

#: Position agreement [m] between a robot's FK and a plugin's closed form for a match.
MATCH_TOL = 1e-9


@dataclass
class Solutions:
    """All IK branches at M values of the swept joints.

    Attributes:
        q: configurations, shape (M, B, n), in the robot's joint order, angles
            wrapped to [−π, π); entries of invalid branches are unspecified.
        valid: shape (M, B), True where branch b has a solution.
        margins: fold margins, shape (M, K); a branch needs ``margins ≥ 0``.
    """

    q: NDArray[np.float64]
    valid: NDArray[np.bool_]
    margins: NDArray[np.float64]


@dataclass
class GridSolutions:
    """All IK branches on a block of the grid (the product of the axes).

    Attributes:
        shape: the block's grid shape (one length per swept joint).
        fold_ok: shape (K, cells), cells in C order: True where fold margin k is ≥ 0.
        cells: flat indices (C order) of the cells with at least one valid
            branch, shape (M,), increasing.
        q: configurations of those cells, shape (M, B, n), angles in [−π, π).
        valid: shape (M, B).
    """

    shape: tuple[int, ...]
    fold_ok: NDArray[np.bool_]
    cells: NDArray[np.intp]
    q: NDArray[np.float64]
    valid: NDArray[np.bool_]


class SweepPlugin(ABC):
    """Closed-form IK of one arm for the sweep: all branches, vectorised.

    Subclasses set the class attributes and implement :meth:`forward` and
    :meth:`solve`; overriding :meth:`solve_grid` (to compute terms of one
    swept joint once per row) and :meth:`check_target` is optional.

    Attributes:
        name: plugin name (``smm sweep`` reports it).
        description: one line.
        task_kinds: task kinds the closed form solves (``position``, …).
        complete_task_kinds: the task kinds for which the sweep is a *complete
            finder* (finds every component within its stated bound); None means
            all of ``task_kinds``. For the others the sweep still runs, reports
            ``complete: false`` and a reason, and the hybrid and atlas finders
            use the CA instead (:meth:`is_complete_finder`).
        n_joints: number of joints n of the arm.
        swept: indices of the swept joints, in joint order (r of them).
        n_branches: IK branches per grid cell B.
        folds: per margin k, the branch pairs that coincide where ``m_k = 0``.
        junction_radius: grid cells around a junction whose sheets it joins.
        finder_n: grid points per axis when the sweep serves as the finder of
            ``hybrid`` / ``atlas --all-components`` and no N is given: the paper's
            sweep needs N = 300 for its grid bound; ssik's t axis is exact at any N,
            so 150 (joint steps ≤ 0.042 rad) saves points to check and cover.
    """

    name: ClassVar[str]
    description: ClassVar[str] = ""
    task_kinds: ClassVar[tuple[str, ...]] = ("position",)
    complete_task_kinds: ClassVar[tuple[str, ...] | None] = None
    n_joints: ClassVar[int]
    swept: ClassVar[tuple[int, ...]]
    n_branches: ClassVar[int]
    folds: ClassVar[tuple[tuple[tuple[int, int], ...], ...]] = ()
    #: Radius [grid cells] around a junction within which its branches' sheets are joined.
    junction_radius: ClassVar[float] = 3.0
    #: Default N of the sweep as a finder (see the class docstring).
    finder_n: ClassVar[int] = 300
    #: Absolute noise rule: components with fewer grid points are noise; None: the
    #: sweep's ``noise_fraction`` rule (a fraction of all grid points).
    noise_points: ClassVar[int | None] = None
    #: Components with fewer grid points are fragments, joined to a larger component
    #: within :attr:`fragment_radius` (:mod:`smm_pin.sweep.fragments`); 0: none.
    fragment_points: ClassVar[int] = 0
    #: Largest joint-space distance from a fragment to the component it joins [rad].
    fragment_radius: ClassVar[float] = 0.0

    # -- to implement ---------------------------------------------------------------
    @abstractmethod
    def forward(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """The task map in closed form.

        Args:
            q: configurations, shape (P, n) [rad].

        Returns:
            Task values (end-effector positions [m] for a position task), shape (P, m).
        """

    @abstractmethod
    def solve(self, target: NDArray[np.float64], params: NDArray[np.float64]) -> Solutions:
        """Every IK branch at M values of the swept joints.

        Args:
            target: the task target (``[x, y, z]`` [m] for a position task).
            params: swept joint values, shape (M, r) [rad].

        Returns:
            The branches, their validity and the fold margins.
        """

    # -- optional -----------------------------------------------------------------
    def check_target(self, target: NDArray[np.float64]) -> str | None:
        """Reject a degenerate target, or say why the manifold is empty.

        Args:
            target: the task target.

        Returns:
            None for a target the sweep handles, or the reason the result is
            empty (e.g. out of reach).

        Raises:
            InvalidTarget: a target the swept joints do not parametrise.
        """
        return None

    def is_complete_finder(self, kind: str) -> bool:
        """True when the sweep finds every component of a task of this kind.

        Args:
            kind: a task kind (``position``, ``pose``, ``axis``, …).

        Returns:
            ``kind`` is in :attr:`complete_task_kinds` (all of :attr:`task_kinds`
            when that is None).
        """
        kinds = self.task_kinds if self.complete_task_kinds is None else self.complete_task_kinds
        return kind in kinds

    def incomplete_reason(self, kind: str) -> str | None:
        """Why the sweep is no complete finder for ``kind`` at this target, if it says.

        A bound plugin may withdraw completeness at one target (ssik: an exact
        singularity on its axis); None (the default) lets the driver say the
        plugin is not proven a complete finder for the kind.
        """
        return None

    def completeness_bound(self, kind: str) -> str:
        """The bound behind ``complete`` for a task of this kind (``info["complete_bound"]``).

        Args:
            kind: a task kind the plugin is a complete finder for.

        Returns:
            One sentence; by default the grid bound of the paper's sweep.
        """
        return "every manifold at least two grid cells wide in the swept joints, no noise points"

    def check_resolution(self, target: NDArray[np.float64], n: int) -> None:
        """Reject a target the N-point grid cannot resolve (default: every target is fine).

        Args:
            target: the task target.
            n: grid points per swept joint.

        Raises:
            InvalidTarget: the swept joints stop parametrising the manifold well near
                this target at this resolution; the message names what works.
        """
        return None

    def junctions(
        self, target: NDArray[np.float64]
    ) -> list[tuple[NDArray[np.float64], tuple[tuple[int, ...], ...]]]:
        """Points where the swept joints stop parametrising the manifold and branches meet.

        Returns:
            ``(params, groups)`` pairs: swept joint values, shape (r,) [rad], and
            groups of branches that meet there (the grid clustering joins them).
        """
        return []

    def junction_points(
        self, target: NDArray[np.float64], params: NDArray[np.float64], count: int
    ) -> NDArray[np.float64]:
        """``count`` configurations on the manifold over a junction (refinement adds them).

        Returns:
            Shape (G, count, n): one set per group of :meth:`junctions`.
        """
        return np.zeros((0, count, self.n_joints))

    def refine_points(
        self, target: NDArray[np.float64], grid, spacing: float
    ) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
        """Points the plugin adds on refinement, beyond the folds and junctions.

        Args:
            target: the task target.
            grid: the raw sweep (:class:`~smm_pin.sweep.grid.SweepGrid`).
            spacing: target joint-space spacing [rad].

        Returns:
            Configurations (R, n) and, per point, the index of the grid point
            (in the sweep's point order) whose component it joins (R,).
        """
        return np.zeros((0, self.n_joints)), np.zeros(0, dtype=np.int64)

    def warnings(self, target: NDArray[np.float64]) -> list[str]:
        """Known limitations of the sweep at this target (reported in ``info``)."""
        return []

    def solve_grid(
        self,
        target: NDArray[np.float64],
        axes: Sequence[NDArray[np.float64]],
        out: NDArray[np.float64] | None = None,
    ) -> GridSolutions:
        """Every IK branch on the product grid of ``axes`` (C order, first axis slowest).

        The default evaluates :meth:`solve` at every cell; plugins override it
        to compute terms that depend on one swept joint once per row.

        Args:
            target: the task target.
            axes: one 1-D array of values per swept joint [rad].
            out: optional 1-D float64 buffer with room for B × cells × n values;
                a plugin may write ``q`` into its start (and return a view of it)
                to spare the driver a copy.

        Returns:
            The block's solutions.
        """
        shape = tuple(len(a) for a in axes)
        mesh = np.meshgrid(*axes, indexing="ij")
        params = np.stack([m.reshape(-1) for m in mesh], axis=1)
        sol = self.solve(target, params)
        cells = np.flatnonzero(sol.valid.any(axis=1))
        return GridSolutions(shape, (sol.margins >= 0.0).T, cells, sol.q[cells], sol.valid[cells])

    def bind(self, task) -> SweepPlugin:
        """The plugin that sweeps ``task`` (default: this one; ssik's builds one per task)."""
        return self

    def grid_axes(self, robot: Robot, n: int) -> tuple[list[NDArray[np.float64]], list[bool]]:
        """Values of each grid axis and whether it is a closed full turn.

        The default: N values over each swept joint's range, both ends included.
        """
        axes = [np.linspace(robot.lower[j], robot.upper[j], n) for j in self.swept]
        return axes, [bool(robot.periodic[j]) for j in self.swept]

    def coordinate_names(self, robot: Robot) -> list[str]:
        """Names of the grid axes (default: the swept joints' names)."""
        return [robot.joint_names[j] for j in self.swept]

    def matches(self, robot: Robot, frame: str | None = None) -> bool:
        """Whether ``robot``'s ``frame`` follows this plugin's closed form.

        Compares Pinocchio's forward kinematics with :meth:`forward` at six
        fixed configurations (to :data:`MATCH_TOL`), so the arm is recognised
        by its kinematics whatever its URDF's name or path. The answer is
        cached per robot object and frame.
        """
        if robot.nq != self.n_joints or any(k != "revolute" for k in robot.joint_kinds):
            return False
        cache = self.__dict__.setdefault("_match_cache", weakref.WeakKeyDictionary())
        key = frame or robot.default_frame
        known = cache.setdefault(robot, {})
        if key not in known:
            qs = np.random.default_rng(20250101).uniform(-np.pi, np.pi, size=(6, self.n_joints))
            qs[0] = 0.0
            expected = self.forward(qs)
            got = np.array([robot.frame_position(q, frame) for q in qs])
            known[key] = bool(
                got.shape == expected.shape and np.max(np.abs(got - expected)) < MATCH_TOL
            )
        return known[key]

    def __repr__(self) -> str:
        return f"<sweep plugin {self.name!r}: swept {self.swept}, {self.n_branches} branches>"


_REGISTRY: dict[str, SweepPlugin] = {}


def register_plugin(plugin: SweepPlugin) -> SweepPlugin:
    """Make a plugin available to the sweep (a later one of the same name replaces it).

    Args:
        plugin: an instance of a :class:`SweepPlugin` subclass.

    Returns:
        The plugin.

    Raises:
        InvalidParameter: not a plugin, or inconsistent class attributes.
    """
    if not isinstance(plugin, SweepPlugin):
        raise InvalidParameter("sweep plugin", plugin, "an instance of a SweepPlugin subclass")
    swept = tuple(getattr(plugin, "swept", ()))
    n = getattr(plugin, "n_joints", 0)
    if not swept or len(set(swept)) != len(swept) or not all(0 <= j < n for j in swept):
        raise InvalidParameter(
            f"swept joints of plugin {plugin.name!r}", swept, f"distinct indices in [0, {n})"
        )
    b = getattr(plugin, "n_branches", 0)
    for pairs in plugin.folds:
        for i, j in pairs:
            if not (0 <= i < b and 0 <= j < b and i != j):
                raise InvalidParameter(
                    f"fold pair of plugin {plugin.name!r}", (i, j), f"two branches in [0, {b})"
                )
    _REGISTRY[plugin.name] = plugin
    return plugin


def unregister_plugin(name: str) -> None:
    """Remove a registered plugin (tests use it to clean up)."""
    if name not in _REGISTRY:
        raise InvalidParameter("sweep plugin", name, f"one of {plugins()}")
    del _REGISTRY[name]


def plugins() -> list[str]:
    """Names of the registered plugins, sorted."""
    return sorted(_REGISTRY)


def find_plugin(robot: Robot, frame: str | None = None) -> SweepPlugin | None:
    """The registered plugin whose closed form matches ``robot`` (at ``frame``), or None."""
    for name in plugins():
        plugin = _REGISTRY[name]
        if plugin.matches(robot, frame):
            return plugin
    return None
