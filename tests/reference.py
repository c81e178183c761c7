"""Independent references for the component counts: used by tests only, never by the toolkit.

Two kinds, neither computed by a method of the package:

- :func:`panda_pose_reference` — closed form. frankik (He & Liu 2021, an
  analytic IK of the Franka Panda, PyPI ``frankik``) returns, for a flange pose
  and a value of joint 7, every IK solution (up to four branches). Sweeping q7
  densely over its limits, keeping the in-limit solutions and gluing them into
  arcs gives the self-motion curves of the pose task exactly, up to the q7
  resolution.
- :func:`brute_force_reference` — brute force. A dense seeded (stratified)
  sample of the joint box is projected onto the manifold by pseudo-inverse
  Newton (:func:`smm_pin.kinematics.batch_task.newton_project`: projection, not a
  method), the converged in-limit points are joined when within a stated
  radius (wrap-around distances), and the connected components are counted.
- :func:`ssik_pose_reference` — closed form. ssik's self-motion charts (the iiwa's
  SRS class: every branch q(t) of the swivel angle t in closed form), each cut to the
  joint box by ssik's own exact bisection, the pieces glued where their ends meet.
- :func:`dh5_axis_reference` — the dh5 base-axis target [0, 0, 0.5]: brute force
  for the regular part plus the analytic singular circle.

Random reachable targets: :func:`random_reachable` (FK of a seeded random
in-limit configuration).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

import smm_pin
from smm_pin.ca.seeding import stratified_sample
from smm_pin.components.neighbors import WrappedKDTree
from smm_pin.kinematics.batch_task import BatchTask, newton_project

__all__ = [
    "ARM4_URDF",
    "ISSUE_POSE",
    "Reference",
    "brute_force_reference",
    "dh5_axis_reference",
    "panda_pose_reference",
    "random_arm_urdf",
    "random_reachable",
    "ssik_pose_reference",
]

#: The Panda pose of issue 10 (x y z [m], roll pitch yaw [rad]): ``smm hybrid`` exited 2
#: there (a CA point on a joint limit), and its slot 2 has an in-limit piece only 1.4e-3
#: rad of q7 wide (10 components).
ISSUE_POSE = [
    0.405536296700583,
    0.342262300743676,
    0.722064410446832,
    0.284746480479640,
    -0.712160215199845,
    -2.282294046807012,
]

#: A 4R arm that has no sweep plugin (any URDF): z, y, y, x joints, limits on three of
#: them, tool 0.15 m past the last joint off its axis. Position task: r = 1 curves.
ARM4_URDF = """<?xml version="1.0"?>
<robot name="arm4">
  <link name="base"/><link name="l1"/><link name="l2"/><link name="l3"/><link name="l4"/>
  <link name="tool"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.2"/><axis xyz="0 0 1"/>
    <limit lower="-2.6" upper="2.6" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" effort="1" velocity="1"/></joint>
  <joint name="j3" type="continuous"><parent link="l2"/><child link="l3"/>
    <origin xyz="0.3 0 0"/><axis xyz="0 1 0"/></joint>
  <joint name="j4" type="revolute"><parent link="l3"/><child link="l4"/>
    <origin xyz="0.25 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-2.8" upper="2.8" effort="1" velocity="1"/></joint>
  <joint name="tool_joint" type="fixed"><parent link="l4"/><child link="tool"/>
    <origin xyz="0.05 0.15 0"/></joint>
</robot>
"""


def random_arm_urdf(
    seed: int, joints: int = 4, half_range: tuple[float, float] = (0.5, 1.2)
) -> str:
    """A random serial arm with tight joint limits, as URDF (seeded; tests only).

    Joint 1 turns about z at 0.2 m; each further joint about a random x, y or z axis,
    offset by a random vector with one coordinate in [0.15, 0.35] m and the others in
    [−0.3, 0.3] m; a fixed tool frame ``tool`` at a random offset in [−0.2, 0.2]³ m.
    Every joint is revolute with limits c ± w, c ∈ [−1, 1] and w ∈ ``half_range`` [rad]:
    tight, so position targets have short arcs between two limits.
    """
    rng = np.random.default_rng(seed)
    axes = {"x": "1 0 0", "y": "0 1 0", "z": "0 0 1"}
    links = "".join(f'<link name="l{i}"/>' for i in range(joints + 1)) + '<link name="tool"/>'
    parts = []
    for i in range(joints):
        ax = "z" if i == 0 else str(rng.choice(["x", "y", "z"]))
        off = rng.uniform(-0.3, 0.3, 3) if i else np.array([0.0, 0.0, 0.2])
        if i:
            off[rng.integers(3)] = rng.uniform(0.15, 0.35)
        c, w = rng.uniform(-1.0, 1.0), rng.uniform(*half_range)
        parts.append(
            f'<joint name="j{i + 1}" type="revolute"><parent link="l{i}"/>'
            f'<child link="l{i + 1}"/><origin xyz="{off[0]:.4f} {off[1]:.4f} {off[2]:.4f}"/>'
            f'<axis xyz="{axes[ax]}"/><limit lower="{c - w:.4f}" upper="{c + w:.4f}" '
            'effort="1" velocity="1"/></joint>'
        )
    t = rng.uniform(-0.2, 0.2, 3)
    parts.append(
        f'<joint name="tj" type="fixed"><parent link="l{joints}"/><child link="tool"/>'
        f'<origin xyz="{t[0]:.4f} {t[1]:.4f} {t[2]:.4f}"/></joint>'
    )
    return f'<?xml version="1.0"?><robot name="rand{seed}">{links}{"".join(parts)}</robot>'


@dataclass
class Reference:
    """A reference set of components.

    Attributes:
        count: number of connected components.
        points: configurations on the manifold, (P, n) [rad].
        labels: component label of each point, (P,) in 0..count−1.
        valid: False when the reference cannot vouch for its count (``note`` says why).
        note: how the count was obtained / why it is not valid.
    """

    count: int
    points: np.ndarray
    labels: np.ndarray
    valid: bool = True
    note: str = ""
    sizes: list[int] = field(default_factory=list)


def _components(n_nodes: int, edges: np.ndarray) -> tuple[int, np.ndarray]:
    """Connected components of an undirected graph given as an (E, 2) edge list."""
    e = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    graph = coo_matrix((np.ones(e.shape[0]), (e[:, 0], e[:, 1])), shape=(n_nodes, n_nodes))
    k, labels = connected_components(graph, directed=False)
    return int(k), labels.astype(np.int64)


def random_reachable(robot: smm_pin.Robot, seed: int, margin: float = 0.05) -> np.ndarray:
    """A random in-limit configuration (``margin`` [rad] inside the box), seeded."""
    rng = np.random.default_rng(seed)
    return rng.uniform(robot.lower + margin, robot.upper - margin)


# --------------------------------------------------------------------------------------------
# Panda pose task: frankik's closed form, glued along q7
# --------------------------------------------------------------------------------------------
def _panda_geometry(robot: smm_pin.Robot) -> dict:
    """Fixed transforms of the Pinocchio Panda that frankik's conventions need.

    frankik's ``fk`` returns the ``panda_hand_tcp`` frame of the fingers-locked model
    (checked in the tests to 1e-9), but its ``ik_full`` takes the *flange*
    (``panda_link8``) pose: O_T_flange = O_T_tcp · (link8_T_tcp)⁻¹.

    The elbow: |O2 O6| (joint 2 origin to the joint 5/6 axes' intersection) depends on
    q4 only and is symmetric about q4 = c (≈ −0.467 rad). frankik returns only the
    solutions with q4 ≤ c; those with q4 ∈ (c, upper] are missed. We compute |O2 O6|(q4)
    so that a target whose q7 sweep could meet that region is flagged not valid.
    """
    q = np.zeros(robot.nq)
    q[3], q[5] = -1.5, 1.5
    tcp = robot.frame_placement(q, "panda_hand_tcp")
    l8 = robot.frame_placement(q, "panda_link8")
    link8_tcp = l8.inverse() * tcp
    q4 = np.linspace(robot.lower[3], robot.upper[3], 20001)
    lengths = []
    for v in q4:
        qq = q.copy()
        qq[3] = v
        lengths.append(
            np.linalg.norm(
                robot.frame_position(qq, "panda_link6") - robot.frame_position(qq, "panda_link2")
            )
        )
    lengths = np.asarray(lengths)
    return {"link8_tcp": link8_tcp, "q4": q4, "elbow": lengths}


def _o6(robot: smm_pin.Robot, flange: pin.SE3, q7: float) -> np.ndarray:
    """The joint 5/6 intersection for a flange pose and q7 [m] (depends on q7 only)."""
    q = np.zeros(robot.nq)
    q[3], q[5], q[6] = -1.5, 1.5, q7
    link6_l8 = robot.frame_placement(q, "panda_link6").inverse() * robot.frame_placement(
        q, "panda_link8"
    )
    return (flange * link6_l8.inverse()).translation


def panda_pose_reference(
    robot: smm_pin.Robot,
    tcp_pose: pin.SE3,
    *,
    n_q7: int = 6001,
    join: float = 0.05,
    glue: float = 1e-3,
) -> Reference:
    """All self-motion components of the Panda pose task, from frankik's closed form.

    Method: q7 takes ``n_q7`` values over its limits (step ≈ 1e-3 rad at the default).
    At each, ``frankik.ik_full`` gives up to four branches; in-limit solutions are the
    nodes. Nodes are joined (a) along the same branch at consecutive q7 samples
    (closed-form branches are continuous while they exist), (b) across branches at
    consecutive samples when within ``join`` rad (a label swap). Where a branch starts
    or stops between two samples, the end is located by bisection on q7 (50 halvings,
    so to ~1e-15 rad) and its configuration becomes a node; ends that coincide within
    ``glue`` rad are joined — two branches meeting at a fold, where q7 stops
    parametrising the curve, meet in one configuration (the branches separate like
    √|Δq7|, so ~1e-7 rad apart at the bisected ends). Ends at a joint limit stay ends.
    Components are the connected components of that graph.

    Why the count is trustworthy: every node satisfies the pose (checked by the tests
    by Pinocchio FK); two distinct components would only be merged by (b) if they
    came within ``join`` = 0.05 rad at the same q7, or by the glue within 1e-3 rad. Every
    arc end must be explained — at a joint limit (within 1e-6 rad) or glued at a fold —
    else frankik lost the branch there (it does at the shoulder singularity q2 = 0,
    where it substitutes a fixed q1) and the reference says ``valid=False``.
    frankik misses the elbow branch q4 ∈ (c, upper] (see :func:`_panda_geometry`);
    when some q7 admits an elbow distance in that range the reference says
    ``valid=False`` and tests must pick another target.

    Args:
        robot: ``load_robot("panda")`` (fingers locked, tool frame ``panda_hand_tcp``).
        tcp_pose: the target pose of ``panda_hand_tcp``.
        n_q7: q7 samples.
        join: cross-branch join radius [rad].
        glue: end-gluing radius [rad].

    Returns:
        The :class:`Reference`.
    """
    import frankik

    geo = _panda_geometry(robot)
    flange = tcp_pose * geo["link8_tcp"].inverse()
    t_flange = flange.homogeneous
    lo, hi = robot.lower, robot.upper
    o2 = robot.frame_position(np.zeros(robot.nq), "panda_link2")
    # region frankik cannot see: elbow lengths reached by q4 ∈ (c, upper], c the stretch
    lens = geo["elbow"]
    blind = lens[int(np.argmax(lens)) :]
    blind_lo, blind_hi = float(blind.min()), float(blind.max())

    def solve(q7: float) -> np.ndarray:
        s = np.asarray(frankik.ik_full(t_flange, None, float(q7), False), dtype=float)
        ok = np.all(np.isfinite(s), axis=1)
        ok[ok] &= np.all((s[ok] >= lo - 1e-12) & (s[ok] <= hi + 1e-12), axis=1)
        s[~ok] = np.nan
        return s

    q7s = np.linspace(lo[6], hi[6], n_q7)
    sols = np.stack([solve(v) for v in q7s])  # (n_q7, 4, 7)
    valid = np.all(np.isfinite(sols), axis=2)
    unsafe = False
    for v in q7s[:: max(1, n_q7 // 600)]:
        d = np.linalg.norm(_o6(robot, flange, v) - o2)
        if blind_lo < d < blind_hi:
            unsafe = True
            break
    nodes = [sols[i, j] for i, j in zip(*np.nonzero(valid), strict=True)]
    index = -np.ones(valid.shape, dtype=np.int64)
    index[valid] = np.arange(len(nodes))
    edges: list[tuple[int, int]] = []
    for i in range(n_q7 - 1):
        for j in range(4):
            if valid[i, j] and valid[i + 1, j]:
                edges.append((index[i, j], index[i + 1, j]))
            for k in range(4):
                if k != j and valid[i, j] and valid[i + 1, k]:
                    if np.linalg.norm(sols[i, j] - sols[i + 1, k]) < join:
                        edges.append((index[i, j], index[i + 1, k]))
    ends: list[int] = []
    for i in range(n_q7 - 1):
        for j in range(4):
            if valid[i, j] != valid[i + 1, j]:
                a, b = (q7s[i], q7s[i + 1]) if valid[i, j] else (q7s[i + 1], q7s[i])
                for _ in range(50):  # a valid, b not
                    m = 0.5 * (a + b)
                    if np.all(np.isfinite(solve(m)[j])):
                        a = m
                    else:
                        b = m
                q_end = solve(a)[j]
                nodes.append(q_end)
                ends.append(len(nodes) - 1)
                edges.append((index[i if valid[i, j] else i + 1, j], len(nodes) - 1))
    pts = np.asarray(nodes).reshape(-1, robot.nq)
    glued = np.zeros(len(ends), dtype=bool)
    if ends:
        e = np.asarray(ends)
        tree = WrappedKDTree(pts[e], np.zeros(robot.nq, dtype=bool))
        for a, b in tree.query_pairs(glue):
            edges.append((e[a], e[b]))
            glued[[a, b]] = True
    # every arc end must be explained: a joint limit, or a fold (glued); else frankik lost
    # the branch there (e.g. at the shoulder singularity q2 = 0) and the count is not vouched
    at_limit = [bool(np.any(np.minimum(pts[i] - lo, hi - pts[i]) < 1e-6)) for i in ends]
    stray = [i for i, g, lim in zip(ends, glued, at_limit, strict=True) if not (g or lim)]
    k, labels = _components(pts.shape[0], np.asarray(edges))
    note = f"frankik closed form, {n_q7} q7 samples, join {join} rad, glue {glue} rad"
    if unsafe:
        note = "the q7 sweep reaches the elbow branch frankik does not return (q4 > c)"
    elif stray:
        note = f"{len(stray)} arc ends neither at a joint limit nor at a fold, e.g. {pts[stray[0]]}"
    return Reference(
        count=k,
        points=pts,
        labels=labels,
        valid=not unsafe and not stray,
        note=note,
        sizes=np.bincount(labels, minlength=k).tolist(),
    )


# --------------------------------------------------------------------------------------------
# Pose task of an arm ssik solves with charts: ssik's closed form, cut to the box, glued
# --------------------------------------------------------------------------------------------
def ssik_pose_reference(
    robot: smm_pin.Robot,
    manipulator,
    pose: pin.SE3,
    *,
    samples: int = 60_000,
    join: float = 0.02,
    glue: float = 1e-6,
) -> Reference:
    """All self-motion components of a pose task from ssik's closed-form charts.

    For arms whose ssik solver has charts (``Manipulator.self_motion``: the iiwa's
    ``seven_r.srs``), written as URDF by :func:`smm_pin.sweep.ssik.urdf.ssik_arm_urdf`
    (so ssik's flange is the robot's ``tool`` frame; the tests check the FK to 1e-12).

    Method: every chart (a branch q(t), t the swivel angle) is restricted to the joint
    box by ssik's ``Chart.restrict`` with the margin min_j min(q_j − lower_j,
    upper_j − q_j): the boundaries are bracketed on ``samples`` points per 2π (step
    1e-4 rad at the default; the iiwa has in-box pieces 1.6e-3 rad of t long) and
    bisected to 1e-10. Each interval of a restricted domain is an arc; arcs whose end
    configurations coincide within ``glue`` rad are one component (a fold, or the
    swivel's wrap-around at ±π).

    Why the count is trustworthy: every arc end must be explained, at a joint limit
    (margin ≤ 1e-7 rad) or glued; else the reference says ``valid=False``. Two arcs
    that come within ``join`` rad of each other anywhere but at glued ends (a crossing
    at a singularity, or a pair too close to tell) also make it ``valid=False``: the
    reference never merges by proximity. Not independent of ssik: a branch ssik's
    closed form lacks is missed (brute force is the check of that).

    Args:
        robot: the robot loaded from the written URDF (frame ``tool``).
        manipulator: the ``ssik.Manipulator`` of the same arm.
        pose: the target pose of ``tool``.
        samples: bracketing samples per 2π of the swivel.
        join: proximity below which two arcs make the reference not vouch [rad].
        glue: end-gluing radius [rad].

    Returns:
        The :class:`Reference` (points: arcs sampled every ≤ 1e-3 rad of t).
    """
    lo, hi = robot.lower, robot.upper
    bounded = ~robot.periodic

    def margin(q: np.ndarray) -> np.ndarray:
        gap = np.minimum(q - lo, hi - q)
        return np.min(np.where(bounded, gap, np.inf), axis=1)

    manifold = manipulator.self_motion(pose.homogeneous)
    arcs = []
    for label in manifold.labels():
        chart = manifold.by_label(label).restrict(margin, samples=samples)
        for a, b in chart.domain:
            t = np.linspace(a, b, max(20, int(np.ceil((b - a) / 1e-3)) + 1))
            q = np.asarray(chart.q(t), dtype=float).reshape(t.size, robot.nq)
            arcs.append(q[np.all(np.isfinite(q), axis=1)])
    arcs = [q for q in arcs if q.shape[0]]
    if not arcs:
        return Reference(0, np.zeros((0, robot.nq)), np.zeros(0, dtype=np.int64), note="empty")
    ends = np.array([[q[0], q[-1]] for q in arcs]).reshape(-1, robot.nq)  # arc i: 2i, 2i+1
    edges = [(2 * i, 2 * i + 1) for i in range(len(arcs))]
    glued = np.zeros(ends.shape[0], dtype=bool)
    for x, y in WrappedKDTree(ends, robot.periodic).query_pairs(glue):
        edges.append((x, y))
        glued[[x, y]] = True
    at_limit = margin(ends) <= 1e-7
    k, end_labels = _components(ends.shape[0], np.asarray(edges))
    stray = np.nonzero(~(glued | at_limit))[0]
    # arcs closer than ``join`` away from their glued ends: crossing, or too close to tell
    owner = np.concatenate([np.full(q.shape[0], end_labels[2 * i]) for i, q in enumerate(arcs)])
    pts = np.concatenate(arcs)
    close = [
        (a, b)
        for a, b in WrappedKDTree(pts, robot.periodic).query_pairs(join)
        if owner[a] != owner[b]
    ]
    note = f"ssik charts cut to the box ({samples} samples per 2π), glued within {glue} rad"
    if stray.size:
        note = f"{stray.size} arc ends neither at a joint limit nor glued, e.g. {ends[stray[0]]}"
    elif close:
        note = f"two components come within {join} rad of each other: cannot tell them apart"
    return Reference(
        count=k,
        points=pts,
        labels=owner,
        valid=not stray.size and not close,
        note=note,
        sizes=np.bincount(owner, minlength=k).tolist(),
    )


# --------------------------------------------------------------------------------------------
# Brute force: dense projection + connectivity
# --------------------------------------------------------------------------------------------
def brute_force_reference(
    task: smm_pin.Task,
    *,
    samples: int = 20_000,
    radius: float = 0.3,
    seed: int = 0,
    rounds: int = 80,
    confirm: bool = False,
    limit_arcs: bool = False,
    bridge: float = 0.0,
) -> Reference:
    """Components of M from a dense projected sample, flooded, joined at ``radius``.

    1. A stratified sample of ``samples`` points of the joint box (seeded) is projected
       by damped pseudo-inverse Newton (steps ≤ 0.3 rad, 80 steps, residual ≤ 1e-12,
       clipped to the box); converged in-limit points with task error ≤ 1e-9 are kept.
    2. Flood: points are kept one per voxel of side radius/3. In each round, every
       point of the frontier (all at first) gets three jittered starts (Gaussian,
       σ = radius/3 per coordinate) projected with a distance budget of one radius
       (a start within radius/3 of a joint limit is also projected onto that limit's
       face, the coordinate held fixed: thin in-box strips along a limit connect
       pieces that starts from inside rarely reach);
       points in new voxels join the next frontier, with a random half of the old
       one. Once a round adds under 1 % new voxels, the component count is taken
       every round; when four counts in a row agree, one more round starts from
       every point, and the flood stops if the count is still the same
       (``valid``), or after ``rounds`` rounds (``valid=False``).
    3. Points within ``radius`` (wrap-around distance) are joined; the connected
       components are counted.

    Trust: the flood fills each component to voxel resolution, so a component is
    counted once when its points are radius-connected; two components are merged only
    when they come closer than ``radius``. A component whose Newton basin holds a
    fraction v of the box is missed by step 1 with probability ≤ (1 − v)^samples.
    ``note`` records whether the flood converged; ``valid`` is False when it did not,
    or when a component has fewer than 5 points (below the flood's resolution) —
    unless ``limit_arcs`` explains it (below).

    ``limit_arcs`` (curves, r = 1, only): a piece under 5 points whose points lie on
    two distinct joint-limit faces (a coordinate exactly at a limit, as the face
    projection leaves it) is an arc bounded by limits at both ends, shorter than the
    flood's voxel (the iiwa has arcs 0.003 rad long between its q3 and q6 limits):
    both its ends are seen, so it is counted and does not void the reference. A curve
    piece seen at one end only still does.

    ``bridge`` [rad] (curves, r = 1, only; 0: off): the flood can stop while it still
    creeps along a fast stretch of a curve (the Panda pose target of seed 1: q3 and q5
    turn together, 0.38 rad gaps left unfilled, 8 pieces counted for 6 curves, both
    floods agreeing). For every two pieces whose nearest points are within ``bridge``,
    the curve is walked from the nearest point of either piece, both ways, in steps of
    radius/10 along the null-space direction of J (SVD) each projected back by Newton
    (task error ≤ 1e-12, inside the limits), for at most 2·bridge/step steps; pieces a
    walk reaches (within radius/3 of one of their points) are joined: the walk's points
    join the reference's. A join is a chain of points on M radius/10 apart: connection
    at that resolution.

    Args:
        task: any task.
        samples: global sample size.
        radius: join radius [rad].
        seed: random seed.
        rounds: flood rounds at most.
        confirm: run a second flood with seed + 1; the reference is valid only when both
            give the same count (small radii can leave a curve split in two).

    Returns:
        The :class:`Reference`.
    """
    if confirm:
        kw = {"samples": samples, "radius": radius, "rounds": rounds, "limit_arcs": limit_arcs}
        kw["bridge"] = bridge
        first = brute_force_reference(task, seed=seed, **kw)
        second = brute_force_reference(task, seed=seed + 1, **kw)
        if first.count != second.count:
            first.valid = False
            first.note += f"; a second flood (seed {seed + 1}) gives {second.count}"
        return first
    robot = task.robot
    bt = BatchTask(task)
    rng = np.random.default_rng(seed)
    voxel = radius / 3.0
    bounded = ~robot.periodic

    def project(starts: np.ndarray, budget: float | None) -> np.ndarray:
        # starts near a limit also try that limit's face (coordinate held on it): thin
        # in-box strips along a limit are hard to hit from the inside
        gap = np.where(bounded, np.minimum(starts - robot.lower, robot.upper - starts), np.inf)
        axis = np.argmin(gap, axis=1)
        near = np.nonzero(gap[np.arange(starts.shape[0]), axis] < voxel)[0]
        face = starts[near].copy()
        ax = axis[near]
        side = np.where(
            face[np.arange(near.size), ax] - robot.lower[ax]
            < robot.upper[ax] - face[np.arange(near.size), ax],
            robot.lower[ax],
            robot.upper[ax],
        )
        face[np.arange(near.size), ax] = side
        starts = np.concatenate([starts, face])
        fixed = np.concatenate([np.full(starts.shape[0] - near.size, -1), ax])
        keep = []
        for i in range(0, starts.shape[0], 4096):
            p = newton_project(
                bt,
                starts[i : i + 4096],
                tol=1e-12,
                max_iter=80,
                max_step=0.3,
                max_distance=budget,
                fixed=fixed[i : i + 4096],
            )
            q = robot.wrap(p.q[p.converged])
            keep.append(q[robot.within_limits(q)])
        q = np.concatenate(keep) if keep else np.zeros((0, robot.nq))
        return q[bt.errors(q) <= 1e-9] if q.shape[0] else q

    def keys(q: np.ndarray) -> np.ndarray:
        return np.floor((q - robot.lower) / voxel).astype(np.int64)

    pts = project(stratified_sample(robot, samples, rng), None)
    if pts.shape[0] == 0:
        return Reference(0, pts, np.zeros(0, dtype=np.int64), note="no point converged")
    _, first = np.unique(keys(pts), axis=0, return_index=True)
    pts = pts[np.sort(first)]
    converged = False
    front = pts
    counts: list[int] = []
    full_pass = False
    for _ in range(rounds):
        starts = np.repeat(front, 3, axis=0)
        new = project(starts + rng.normal(0.0, voxel, starts.shape), radius)
        both = np.concatenate([pts, new])
        _, first = np.unique(keys(both), axis=0, return_index=True)
        fresh = np.sort(first[first >= pts.shape[0]])
        # the rest of the front gets another chance: a small piece's front is kept alive
        front = np.concatenate([both[fresh], front[rng.random(front.shape[0]) < 0.5]])
        pts = both[np.sort(first)]
        if fresh.size < 0.01 * pts.shape[0]:
            tree = WrappedKDTree(pts, robot.periodic)
            counts.append(_components(pts.shape[0], tree.query_pairs(radius))[0])
            if full_pass and counts[-1] == counts[-2]:
                converged = True
                break
            full_pass = len(counts) >= 4 and len(set(counts[-4:])) == 1
            if full_pass:  # confirm with one round from every point
                front = pts
    tree = WrappedKDTree(pts, robot.periodic)
    edges = tree.query_pairs(radius)
    k, labels = _components(pts.shape[0], edges)
    bridges = 0
    if bridge > 0 and task.redundancy == 1 and k > 1:
        walks = _bridges(task, bt, pts, labels, k, bridge, radius)
        bridges = len(walks)
        if bridges:  # the walks' points (radius/10 apart) join the pieces they connect
            pts = np.concatenate([pts, *walks])
            tree = WrappedKDTree(pts, robot.periodic)
            k, labels = _components(pts.shape[0], tree.query_pairs(radius))
    sizes = np.bincount(labels, minlength=k)
    # a piece of under 5 voxels is below what the flood resolves: no claim about it, unless
    # it is a curve arc whose two ends are both seen on limit faces (``limit_arcs``)
    small = np.nonzero(sizes < 5)[0]
    arcs = 0
    if limit_arcs and task.redundancy == 1:
        for piece in small:
            p = pts[labels == piece]
            faces = {(j, 0) for j in np.nonzero(np.any(p == robot.lower, axis=0) & bounded)[0]}
            faces |= {(j, 1) for j in np.nonzero(np.any(p == robot.upper, axis=0) & bounded)[0]}
            arcs += len(faces) >= 2
    tiny = int(small.size) - arcs
    return Reference(
        count=k,
        points=pts,
        labels=labels,
        valid=converged and tiny == 0,
        note=f"{samples} projected samples, flooded ({'converged' if converged else 'cut'}), "
        f"join radius {radius} rad"
        + (f", {tiny} pieces under 5 points" if tiny else "")
        + (f", {arcs} arcs under 5 points between two limit faces" if arcs else "")
        + (f", {bridges} pieces joined by walks along the curve" if bridges else ""),
        sizes=np.bincount(labels, minlength=k).tolist(),
    )


def _bridges(task, bt, pts, labels, k, bridge, radius) -> list[np.ndarray]:
    """The walks (each (W, n), points on M) that join two brute-force pieces of a curve.

    See ``bridge`` in :func:`brute_force_reference`: steps of radius/10 along the
    null-space direction of J (SVD), each projected back by Newton (≤ 1e-12, in limits).
    """
    robot = task.robot
    step = radius / 10.0
    trees = [WrappedKDTree(pts[labels == c], robot.periodic) for c in range(k)]
    rows = [np.flatnonzero(labels == c) for c in range(k)]

    def tangent(q: np.ndarray) -> np.ndarray:
        return np.linalg.svd(task.jacobian(q))[2][-1]

    def walk(q: np.ndarray, sign: float, home: int) -> np.ndarray | None:
        t = sign * tangent(q)
        path = []
        for _ in range(int(2 * bridge / step)):
            p = newton_project(bt, (q + step * t)[None], tol=1e-12, max_iter=50, max_step=step)
            if not p.converged[0] or not robot.within_limits(p.q[:1])[0]:
                return None
            new = robot.wrap(p.q[0])
            t_new = tangent(new)
            t = t_new if t_new @ t >= 0 else -t_new
            q = new
            path.append(q)
            for c in range(k):
                if c != home and trees[c].query(q[None])[0][0] < radius / 3.0:
                    return np.asarray(path)
        return None

    walks = []
    for a in range(k):
        for b in range(a + 1, k):
            d, i = trees[a].query(pts[rows[b]])
            j = int(np.argmin(d))
            if d[j] > bridge:
                continue
            # from the nearest point of each piece, both ways, until one walk arrives
            for home, start in ((a, pts[rows[a][i[j]]]), (b, pts[rows[b][j]])):
                path = walk(start, 1.0, home)
                if path is None:
                    path = walk(start, -1.0, home)
                if path is not None:
                    walks.append(path[bt.errors(path) <= 1e-9])
                    break
    return walks


@functools.lru_cache(maxsize=4)
def dh5_axis_reference(z: float = 0.5, *, samples: int = 2000, radius: float = 0.5) -> Reference:
    """dh5 on the base axis [0, 0, z]: brute force for the regular part plus the singular circle.

    At [0, 0, 0.5] the set {(q1, π/2, π, π, 0) : q1 ∈ S¹} reaches the target (the arm
    up, folded down, up again: z = .25 − .25 + .25 + .25 = .5, x = y = 0) and the task
    Jacobian has rank 2 < 3 on it; it is isolated: Newton rarely lands on it, so it is
    added analytically (64 points on the circle), and it is a separate component when
    no brute-force point comes within ``radius`` of it (checked here: else the
    reference says ``valid=False``).

    Cached (tests share it): treat the result as read-only.

    Args:
        z: height [m] (the circle is added only for z = 0.5).
        samples: brute-force sample size.
        radius: join radius [rad].

    Returns:
        The :class:`Reference`.
    """
    robot = smm_pin.load_robot("dh5")
    task = smm_pin.PositionTask(robot, [0.0, 0.0, z])
    ref = brute_force_reference(task, samples=samples, radius=radius)
    if not math.isclose(z, 0.5):
        return ref
    q1 = np.linspace(-math.pi, math.pi, 64, endpoint=False)
    circle = np.column_stack(
        [q1, np.full(64, math.pi / 2), np.full(64, math.pi), np.full(64, math.pi), np.zeros(64)]
    )
    circle = robot.wrap(circle)
    near = WrappedKDTree(circle, robot.periodic).query(ref.points)[0] if ref.points.size else []
    on_circle = np.asarray(near) < radius
    regular = ref.points[~on_circle] if ref.points.size else ref.points
    tree = WrappedKDTree(regular, robot.periodic)
    k, labels = _components(regular.shape[0], tree.query_pairs(radius))
    gap = float(np.min(near[~on_circle])) if np.any(~on_circle) else math.inf
    pts = np.concatenate([regular, circle])
    labels = np.concatenate([labels, np.full(64, k)])
    return Reference(
        count=k + 1,
        points=pts,
        labels=labels,
        valid=gap > radius,
        note=f"brute force + analytic singular circle (regular part {gap:.3f} rad away)",
        sizes=np.bincount(labels, minlength=k + 1).tolist(),
    )
