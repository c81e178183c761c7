"""Dynamic programming over the layered sample graph: the least-cost route through every layer.

Open path (free or fixed start): one forward pass, D_{k+1}(j) = min_i D_k(i) + w(i, j)
over the edges into j, from D_0 = 0 on every sample of waypoint 0 (or on the fixed
start only), then back-pointers from the cheapest sample of the last layer. This
is the exact optimum over the sample graph: every route through the layers is
compared, across every component and every move between components the edges
allow.

Cyclic path: the route must return to its own first sample, which couples start
and end. The cut layer c is the waypoint with the fewest samples (waypoint 0 with
a fixed start); the cycle cost of a start s of layer c is the shortest route
s → … → s around all K edges. One multi-source pass gives, for every s, the lower
bound LB(s) = min over starts s' of the shortest route s' → s ≤ cost(s). Starts are
then evaluated exactly (vectorised, in blocks) in order of increasing LB until the
next LB is no less than the best cycle found: that best cycle is then the exact
cyclic optimum over the sample graph (branch and bound; no start is skipped that
could be better). With more than ``max_starts`` evaluations needed, the search
stops and reports the bound it reached: the optimum over the graph is then
≥ the smallest LB not evaluated (``lower_bound``), and ``exact`` is False.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from .graph import Edges

__all__ = ["DPResult", "cyclic_route", "open_route", "relax"]

#: Candidate entries (starts × edges) per vectorised block of the cyclic search.
BLOCK_ENTRIES = 1 << 22


@dataclass
class DPResult:
    """A route through the layers, or where every route ends.

    Attributes:
        nodes: the route's sample index per layer (K,), in path order; None when none.
        cost: the route's cost over the graph, None when none.
        dead_layer: the first layer no route reaches (K for a cyclic path whose routes
            cannot close), None when a route exists.
        exact: the route is the exact optimum over the sample graph.
        lower_bound: a lower bound on the graph's optimum (= cost when exact).
        info: diagnostics (cut layer, starts evaluated, …).
    """

    nodes: NDArray[np.int64] | None
    cost: float | None
    dead_layer: int | None
    exact: bool
    lower_bound: float | None
    info: dict = field(default_factory=dict)


def relax(d: NDArray[np.float64], e: Edges) -> NDArray[np.float64]:
    """One DP layer: min over the edges into each destination of d[src] + w.

    Args:
        d: costs of layer k, shape (..., n_src) (inf: unreached).
        e: the edges, sorted by ``dst``.

    Returns:
        Costs of layer k + 1, shape (..., n_dst).
    """
    out = np.full((*d.shape[:-1], e.n_dst), np.inf)
    if e.size:
        cand = d[..., e.src] + e.w
        starts = np.flatnonzero(np.r_[True, e.dst[1:] != e.dst[:-1]])
        out[..., e.dst[starts]] = np.minimum.reduceat(cand, starts, axis=-1)
    return out


def _relax_back(d: NDArray[np.float64], e: Edges) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """:func:`relax` for one cost vector (n_src,), with back-pointers (n_dst,) (−1: none)."""
    out = relax(d, e)
    back = np.full(e.n_dst, -1, dtype=np.int64)
    if e.size:
        cand = d[e.src] + e.w
        hit = np.flatnonzero(np.isfinite(cand) & (cand == out[e.dst]))
        dst, first = np.unique(e.dst[hit], return_index=True)
        back[dst] = e.src[hit[first]]
    return out, back


def _forward(d0: NDArray[np.float64], edges: list[Edges]) -> tuple[list, list, int | None]:
    """Forward pass with back-pointers: costs and pointers per layer, first dead layer."""
    costs, backs = [d0], []
    d = d0
    for k, e in enumerate(edges):
        d, back = _relax_back(d, e)
        costs.append(d)
        backs.append(back)
        if not np.isfinite(d).any():
            return costs, backs, k + 1
    return costs, backs, None


def _backtrack(backs: list[NDArray[np.int64]], end: int) -> NDArray[np.int64]:
    nodes = [end]
    for back in reversed(backs):
        nodes.append(int(back[nodes[-1]]))
    return np.array(nodes[::-1], dtype=np.int64)


def open_route(d0: NDArray[np.float64], edges: list[Edges]) -> DPResult:
    """The least-cost route through K = len(edges) + 1 layers (open path).

    Args:
        d0: cost of each sample of layer 0 (0: allowed start, inf: not).
        edges: edges between consecutive layers.

    Returns:
        The exact optimum over the graph, or the first layer no route reaches.
    """
    costs, backs, dead = _forward(np.asarray(d0, dtype=float), edges)
    if dead is not None or not np.isfinite(d0).any():
        return DPResult(None, None, 0 if dead is None else dead, False, None)
    end = int(np.argmin(costs[-1]))
    cost = float(costs[-1][end])
    return DPResult(_backtrack(backs, end), cost, None, True, cost)


def cyclic_route(
    sizes: list[int],
    edges: list[Edges],
    *,
    start_layer: int | None = None,
    allowed: NDArray[np.bool_] | None = None,
    max_starts: int = 4096,
) -> DPResult:
    """The least-cost closed route: K layers, K edges (edge k joins layer k to k + 1 mod K).

    Args:
        sizes: samples per layer (K,).
        edges: K edge sets; ``edges[K − 1]`` closes the loop (layer K − 1 → layer 0).
        start_layer: the cut layer (None: the layer with the fewest samples).
        allowed: which samples of the cut layer may start (None: all).
        max_starts: the most starts evaluated exactly (see the module docstring).

    Returns:
        The route (nodes in path order 0 … K − 1), exact when the bound closed.
    """
    k_layers = len(sizes)
    c = int(np.argmin(sizes)) if start_layer is None else int(start_layer)
    ring = edges[c:] + edges[:c]  # from layer c around to layer c again
    n_c = sizes[c]
    d0 = np.zeros(n_c) if allowed is None else np.where(allowed, 0.0, np.inf)
    d = d0
    for e in ring:  # multi-source pass: lower bounds
        d = relax(d, e)
    lb = np.where(np.isfinite(d0), d, np.inf)
    order = np.argsort(lb, kind="stable")
    order = order[np.isfinite(lb[order])]
    info = {"cut_layer": c, "cut_samples": n_c}
    if order.size == 0:
        return DPResult(None, None, k_layers, False, None, info)
    widest = max(max(e.size for e in ring), 1)
    block = max(1, min(256, BLOCK_ENTRIES // widest))
    best, best_cost, evaluated, lower = -1, np.inf, 0, None
    pos = 0
    while pos < order.size:
        if lb[order[pos]] >= best_cost:
            break
        if evaluated >= max_starts:
            lower = float(lb[order[pos]])
            break
        chunk = order[pos : pos + min(block, max_starts - evaluated)]
        dm = np.full((chunk.size, n_c), np.inf)
        dm[np.arange(chunk.size), chunk] = 0.0
        for e in ring:
            dm = relax(dm, e)
        cycle = dm[np.arange(chunk.size), chunk]
        i = int(np.argmin(cycle))
        if cycle[i] < best_cost:
            best, best_cost = int(chunk[i]), float(cycle[i])
        evaluated += chunk.size
        pos += chunk.size
    info.update({"starts_evaluated": evaluated, "starts_with_route": int(order.size)})
    if best < 0:  # every evaluated start fails to close (and the budget ran out)
        return DPResult(None, None, k_layers, False, lower, info)
    d_start = np.full(n_c, np.inf)
    d_start[best] = 0.0
    _, backs, _ = _forward(d_start, ring)
    ring_nodes = _backtrack(backs, best)[:-1]  # drop the repeated start
    nodes = np.roll(ring_nodes, c)  # back to path order: layer c sits at index c
    exact = lower is None
    return DPResult(nodes, best_cost, None, exact, best_cost if exact else lower, info)
