"""The layered graph: consecutive waypoints' samples joined where the step bound allows.

Layer k holds the samples of waypoint k (:mod:`.samples`). An edge joins sample i
of layer k to sample j of layer k + 1 when the largest joint change between them,
wrap-aware on periodic joints, is ≤ ``max_step`` (a Chebyshev ball, found with a
k-d tree whose periodic axes wrap, as :class:`smm_pin.components.neighbors.WrappedKDTree`
does; both layers share one coordinate map). Its weight is the step's cost,
‖diag(w) · wrap(q_j − q_i)‖₂ (w: the per-joint weights, ones by default).

Collisions are checked lazily (as a lazy PRM does): the dynamic program runs on
edges whose two ends are collision-free (the finders return free samples), then
only the edges of its optimum are checked along the straight joint segment at
``collision_resolution``; colliding edges are removed and the program rerun until
its optimum is free (:func:`edge_is_free`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from ...kinematics.angles import TWO_PI, wrapped_delta
from ...validation import check_memory

__all__ = [
    "EDGE_BYTES",
    "Edges",
    "build_graph",
    "component_changes",
    "cross_pairs",
    "edge_is_free",
    "layer_edges",
    "nearest_step",
]

#: Neighbours asked for first per sample (more for the samples that have more).
FIRST_K = 16
#: Slack on the step bound for the floating-point re-check of the tree's pairs [rad].
STEP_SLACK = 1e-12


@dataclass
class Edges:
    """Edges from layer k (``src``) to layer k + 1 (``dst``), sorted by ``dst``.

    Attributes:
        src: source sample indices, (E,) int32.
        dst: destination sample indices, (E,) int32, non-decreasing.
        w: step costs, (E,) float64.
        n_src: samples in layer k.
        n_dst: samples in layer k + 1.
    """

    src: NDArray[np.int32]
    dst: NDArray[np.int32]
    w: NDArray[np.float64]
    n_src: int
    n_dst: int

    @property
    def size(self) -> int:
        """Number of edges E."""
        return int(self.src.size)

    def remove(self, mask: NDArray[np.bool_]) -> None:
        """Drop the edges where ``mask`` (E,) is True (order kept)."""
        keep = ~mask
        self.src, self.dst, self.w = self.src[keep], self.dst[keep], self.w[keep]


def _box(
    periodic: NDArray[np.bool_], lower: NDArray[np.float64], upper: NDArray[np.float64], r: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Offset and box size of the shared k-d tree map (periodic axes wrap at 2π)."""
    offset = np.where(periodic, math.pi, -lower + r)
    # bounded axes: twice the range plus margins, so the tree's wrapping never shortens them
    box = np.where(periodic, TWO_PI, 2.0 * (upper - lower) + 4.0 * r + 1.0)
    return offset, box


def _map(q: NDArray[np.float64], offset: NDArray, box: NDArray, periodic: NDArray) -> NDArray:
    x = q + offset
    x[:, periodic] = np.mod(x[:, periodic], TWO_PI)
    x[:, periodic] = np.where(x[:, periodic] >= TWO_PI, 0.0, x[:, periodic])
    return np.clip(x, 0.0, np.nextafter(box, 0.0))


def cross_pairs(
    a: NDArray[np.float64],
    b: NDArray[np.float64],
    periodic: NDArray[np.bool_],
    lower: NDArray[np.float64],
    upper: NDArray[np.float64],
    r: float,
    workers: int = 1,
) -> tuple[NDArray[np.int32], NDArray[np.int32], NDArray[np.float64]]:
    """Pairs (i, j) with the largest wrap-aware coordinate difference |b_j − a_i|∞ ≤ r.

    Args:
        a: points (A, n) inside the joint box.
        b: points (B, n) inside the joint box.
        periodic: mask (n,).
        lower: lower joint limits (n,).
        upper: upper joint limits (n,).
        r: the radius [rad / m].
        workers: threads of the k-d tree queries (−1: every core).

    Returns:
        Index arrays i (into a) and j (into b, non-decreasing), same length E, and the
        differences wrap(b_j − a_i), shape (E, n).
    """
    if a.shape[0] == 0 or b.shape[0] == 0:
        empty = np.zeros(0, dtype=np.int32)
        return empty, empty, np.zeros((0, a.shape[1]))
    offset, box = _box(periodic, lower, upper, r)
    # the tree holds a; b asks: the pairs come grouped by j, in order (no sort needed)
    tree = cKDTree(_map(a, offset, box, periodic), boxsize=box)
    xb = _map(b, offset, box, periodic)
    radius = r * (1.0 + 1e-9)
    rows = np.arange(b.shape[0])
    found_i, found_j, found_d = [], [], []
    k = FIRST_K
    while rows.size:  # k nearest within r; rows whose k-th is within r are asked again, 4k
        k = min(k, a.shape[0])
        d, i = tree.query(xb[rows], k=k, distance_upper_bound=radius, p=np.inf, workers=workers)
        d, i = d.reshape(rows.size, k), i.reshape(rows.size, k)
        full = np.isfinite(d[:, -1]) & (k < a.shape[0])
        done = ~full
        hit = np.isfinite(d[done])
        found_j.append(np.broadcast_to(rows[done][:, None], hit.shape)[hit])
        found_i.append(i[done][hit])
        found_d.append(d[done][hit])
        rows = rows[full]
        k *= 4
    i = np.concatenate(found_i).astype(np.int32)  # int32: half the memory of long paths
    j = np.concatenate(found_j).astype(np.int32)
    dist = np.concatenate(found_d)
    if len(found_j) > 1:  # rows asked again came last: back in order of j
        order = np.argsort(j, kind="stable")
        i, j, dist = i[order], j[order], dist[order]
    delta = _wrapped_difference(b[j], a[i], periodic)
    # exact re-check in the joints' own coordinates where the tree's map could round
    # across the bound (its distances agree with them to ~1e-15)
    near = np.flatnonzero(dist > r - 1e-9)
    if near.size:
        bad = near[np.abs(delta[near]).max(axis=1) > r + STEP_SLACK]
        if bad.size:
            ok = np.ones(i.size, dtype=bool)
            ok[bad] = False
            return i[ok], j[ok], delta[ok]
    return i, j, delta


def _wrapped_difference(b: NDArray, a: NDArray, periodic: NDArray[np.bool_]) -> NDArray:
    """The difference b − a, periodic coordinates shifted into [−π, π] (nearest turn)."""
    d = b - a
    if periodic.all():
        d -= TWO_PI * np.rint(d / TWO_PI)
    elif periodic.any():
        d[:, periodic] -= TWO_PI * np.rint(d[:, periodic] / TWO_PI)
    return d


def nearest_step(
    a: NDArray[np.float64],
    b: NDArray[np.float64],
    periodic: NDArray[np.bool_],
    lower: NDArray[np.float64],
    upper: NDArray[np.float64],
) -> float:
    """The smallest largest-joint change from any of ``a`` to any of ``b`` (wrap-aware).

    Args:
        a: points (A, n), A ≥ 1.
        b: points (B, n), B ≥ 1.
        periodic: mask (n,).
        lower: lower joint limits (n,).
        upper: upper joint limits (n,).

    Returns:
        min over i, j of |wrap(b_j − a_i)|∞ [rad / m].
    """
    offset, box = _box(periodic, lower, upper, 0.0)
    tb = cKDTree(_map(b, offset, box, periodic), boxsize=box)
    d, _ = tb.query(_map(a, offset, box, periodic), p=np.inf)
    return float(np.min(d))


def layer_edges(
    a: NDArray[np.float64],
    b: NDArray[np.float64],
    periodic: NDArray[np.bool_],
    lower: NDArray[np.float64],
    upper: NDArray[np.float64],
    max_step: float,
    weights: NDArray[np.float64],
    workers: int = 1,
) -> Edges:
    """Edges between two layers within the step bound, with their costs, sorted by ``dst``.

    Args:
        a: layer k samples (A, n).
        b: layer k + 1 samples (B, n).
        periodic: mask (n,).
        lower: lower joint limits (n,).
        upper: upper joint limits (n,).
        max_step: the step bound [rad / m].
        weights: per-joint cost weights (n,).
        workers: threads of the k-d tree queries (−1: every core).

    Returns:
        The :class:`Edges`.
    """
    i, j, delta = cross_pairs(a, b, periodic, lower, upper, max_step, workers)
    delta *= weights
    w = np.sqrt(np.einsum("ij,ij->i", delta, delta))
    return Edges(src=i, dst=j, w=w, n_src=int(a.shape[0]), n_dst=int(b.shape[0]))


#: Bytes one edge holds (two int32 indices, one float64 cost).
EDGE_BYTES = 16


def build_graph(
    samples: list[NDArray[np.float64]],
    pairs: list[tuple[int, int]],
    robot: object,
    max_step: float,
    weights: NDArray[np.float64],
    workers: int = 1,
) -> list[Edges]:
    """The edges of every consecutive pair of layers, within the memory budget.

    After each layer the memory of the whole graph is estimated from the edges so far
    (their mean per step times the steps, :data:`EDGE_BYTES` each, plus the largest
    layer's temporaries) and refused when over :func:`smm_pin.validation.memory_budget`.

    Args:
        samples: the samples of each layer, (P_k, n) each.
        pairs: the (k, k + 1) layer pairs to join (the closing pair last on a cyclic path).
        robot: the robot (periodic mask and joint limits).
        max_step: the step bound [rad / m].
        weights: per-joint cost weights (n,).
        workers: threads of the neighbour queries.

    Returns:
        One :class:`Edges` per pair.

    Raises:
        MemoryBudgetExceeded: the graph would not fit.
    """
    out: list[Edges] = []
    for a, b in pairs:
        out.append(
            layer_edges(
                samples[a],
                samples[b],
                robot.periodic,  # type: ignore[attr-defined]
                robot.lower,  # type: ignore[attr-defined]
                robot.upper,  # type: ignore[attr-defined]
                max_step,
                weights,
                workers,
            )
        )
        total = sum(e.size for e in out) / len(out) * len(pairs) * EDGE_BYTES
        widest = max(e.size for e in out) * (EDGE_BYTES + 8 * samples[a].shape[1] * 2)
        check_memory(
            f"a plan graph of {len(pairs)} steps (~{sum(e.size for e in out) // len(out):,} "
            "edges a step)",
            total + widest,
            "use a coarser resolution or fewer waypoints",
        )
    return out


def edge_is_free(
    robot: object, qa: NDArray[np.float64], qb: NDArray[np.float64], resolution: float
) -> bool:
    """True when the straight joint segment qa → qb is free at ``resolution`` [rad].

    Checks the points qa + t · wrap(qb − qa) at spacing ≤ ``resolution`` (largest joint
    change), ends included, with the robot's collision model (``robot.feasible``).
    """
    d = wrapped_delta(qb, qa, robot.periodic)  # type: ignore[attr-defined]
    steps = max(1, math.ceil(float(np.abs(d).max()) / resolution))
    t = np.linspace(0.0, 1.0, steps + 1)[:, None]
    return bool(np.all(robot.feasible(robot.wrap(qa + t * d))))  # type: ignore[attr-defined]


def component_changes(
    labels: list[NDArray[np.int64]], edges: list[Edges], nodes: NDArray[np.int64]
) -> list[int]:
    """Waypoints where the plan enters a component other than its own's continuation.

    The continuation of component c of layer k is the component of layer k + 1 that
    receives most of the graph's edges leaving c. The plan (``nodes``: one sample
    index per layer) changes component at k + 1 when the component of its sample
    there is not the continuation of the component it left.

    Args:
        labels: component label of every sample, per layer.
        edges: the edges between consecutive layers (len(labels) − 1 of them; a cyclic
            plan's closing edges last, when given).
        nodes: the plan's sample per layer.

    Returns:
        Sorted waypoint indices (modulo the layer count for a closing edge).
    """
    out = []
    k_layers = len(labels)
    for k, e in enumerate(edges):
        k1 = (k + 1) % k_layers
        c = labels[k][nodes[k]]
        c_next = labels[k1][nodes[k1]]
        leaving = labels[k][e.src] == c
        if not leaving.any():
            continue
        targets = labels[k1][e.dst[leaving]]
        values, counts = np.unique(targets, return_counts=True)
        if values[int(np.argmax(counts))] != c_next:
            out.append(k1)
    return sorted(out)
