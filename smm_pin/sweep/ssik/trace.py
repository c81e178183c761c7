"""Self-motion loops of a pose task, traced from seeds by pseudo-arclength continuation.

A 7R arm holding a regular pose has a self-motion set of disjoint closed loops
in joint space (r = 1). :func:`trace_loops` follows each loop from a seed, all
loops at once (NumPy batches over the active tracks):

- **predictor**: a step of length ``h_i ≤`` :data:`PREDICT_FILL` × ``coarse``
  along the unit tangent τ (the null vector of the task Jacobian J, oriented
  along the previous tangent);
- **corrector**: Newton on ``f(q) = 0, τ·(q − q_pred) = 0`` (the square system
  ``[J; τᵀ]``), stopped when ‖f‖ ≤ :data:`NEWTON_TOL` or after a Newton step
  below :data:`NEWTON_STOP` (the new residual, quadratically smaller, is
  ≈ 1e-14; every returned point is checked by FK afterwards);
- **step control**: a step is accepted when Newton converged in
  :data:`NEWTON_ITERS` iterations, the chord is at most ``coarse`` long, the
  correction stayed within :data:`MAX_CORRECTION` × ``h_i``, the new point lies
  within :data:`MAX_CORRECTION` × ``step`` of the line along the mean of the two
  tangents, and the tangent turned by at most :data:`MAX_TURN`; otherwise ``h_i``
  halves (and grows back by 1.5 after each accepted step). A track whose step
  falls below :data:`MIN_STEP` stops there: a singular point (``failed``).
- **ends**: every seed starts two tracks, along +τ and −τ. A track ends when its
  chord passes within :data:`HIT_FRACTION` × ``step`` of a seed (another one, or
  its own after :data:`MIN_CLOSE_STEPS` steps: a loop with one seed), or when it
  meets the track coming the other way along its stretch (their chords overlap,
  their tangents point against each other: :func:`~.chords.meetings`). So each
  stretch of a loop between two consecutive seeds is traced once, half from each
  end, in half the rounds; where one of its tracks stops at a singular point,
  the other goes on to the seed, so nothing is lost to one failure.
- **arcs**: two tracks that met make one arc (``met``), from one's seed through
  the meeting point to the other's seed; a track that reached a seed makes an arc
  to (and including) that seed. Such an arc without its reverse (the other
  track failed, or jumped to another loop) is counted in ``unpaired``. Arcs that
  share a seed are on one loop: the caller joins them
  (:class:`~smm_pin.sweep.ssik.seeded.SeededSweep`).

**Coarse steps.** The rounds of the batch, not its rows, set the time (each
round's FK is per-call-overhead bound), so the predictor may step up to
``coarse`` (> ``step``) where the loop is straight, and the caller densifies the
arcs to ``step`` afterwards in one batch (:func:`~.densify.densify_arcs`). What
keeps a track on its loop is tied to ``step``, not to ``coarse``: the seed
radius, and the side bound (a corrector that jumped to another loop passing near
with a parallel tangent lands off the line along the mean tangent by the loops'
distance; on a smooth curve the offset is ≈ κ′ L³, zero on a circle). A chord of
length L whose tangent turns by θ ≤ MAX_TURN lies within L θ / 8 of a circular
loop (L θ / 4 at worst): 0.008 (0.017) rad at L = 0.225 = 0.9 × 2.5 × 0.1,
inside the seed radius 0.02 at ``step`` = 0.1.

Folds of a joint coordinate need no special care: the loop is followed by arc
length, not by a joint. Two distinct loops closer than ``HIT_FRACTION × step``
to a seed (or to a meeting point) would be merged: a near-singular pose.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ...kinematics.angles import wrap_to_pi
from .chords import SeedIndex, distinct, meetings, side_distance

__all__ = [
    "HIT_FRACTION",
    "MAX_CORRECTION",
    "MAX_TURN",
    "MIN_CLOSE_STEPS",
    "MIN_STEP",
    "NEWTON_ITERS",
    "NEWTON_STOP",
    "NEWTON_TOL",
    "PREDICT_FILL",
    "TracedLoops",
    "trace_loops",
]

#: Corrector tolerance on ‖f(q)‖ [m / rad] (a row whose iterate is already this close stops).
NEWTON_TOL = 1e-12
#: The corrector stops after a Newton step whose largest joint change is below this [rad]:
#: Newton converges quadratically there, so the new iterate's residual is ≈ this squared
#: (1e-14) and no further FK is spent to see it (every point is checked by FK later).
NEWTON_STOP = 1e-7
#: Corrector iterations per step at most.
NEWTON_ITERS = 8
#: Largest tangent turn across one accepted step [rad].
MAX_TURN = 0.3
#: A track stops when its step would fall below this [rad]: a singular point.
MIN_STEP = 1e-7
#: The corrector may move a point at most this fraction of its step from the prediction
#: (≈ κ h / 2 on a smooth curve; farther: a jump to another stretch passing near), and
#: off the line along the mean tangent at most this fraction of ``step``.
MAX_CORRECTION = 0.25
#: A chord within this fraction of ``step`` of a seed passes through it (of another
#: track's chord: the two met).
HIT_FRACTION = 0.2
#: A track can close its loop only after this many steps.
MIN_CLOSE_STEPS = 3
#: The prediction steps at most this fraction of ``coarse`` (the rest is room for the
#: correction within the step bound).
PREDICT_FILL = 0.9


@dataclass
class TracedLoops:
    """The arcs :func:`trace_loops` traced.

    Attributes:
        arcs: one array per arc, (L, n), from its seed (``starts``) to the seed it
            ended at (``ends``, −1 when its track failed: then to where it stopped);
            consecutive points at most ``coarse`` apart, unwrapped.
        starts: seed index of each arc's first point.
        ends: seed index of each arc's last point, −1 for a failed track.
        met: the arc joins two tracks that met on their stretch (it is traced once).
        forward: the arc's first track left its seed along +τ (the seed's SVD tangent).
        failed: tracks that stopped at a singular point or ran out of steps.
        unpaired: arcs k → j (not met) with no arc j → k (a failed or jumping track).
        step: the resolution [rad] (seed radius and jump bound).
        coarse: the step bound [rad] (≥ ``step``).
        steps: accepted steps of every track (work done).
        rounds: rounds of the batch (each one Newton correction of every live track).
        seed_count: distinct seeds traced from (``seeds`` holds them).
    """

    arcs: list[NDArray[np.float64]]
    starts: NDArray[np.intp] = field(default_factory=lambda: np.zeros(0, dtype=np.intp))
    ends: NDArray[np.intp] = field(default_factory=lambda: np.zeros(0, dtype=np.intp))
    met: NDArray[np.bool_] = field(default_factory=lambda: np.zeros(0, dtype=bool))
    forward: NDArray[np.bool_] = field(default_factory=lambda: np.zeros(0, dtype=bool))
    seeds: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 7)))
    failed: int = 0
    unpaired: int = 0
    step: float = 0.0
    coarse: float = 0.0
    steps: int = 0
    rounds: int = 0
    seed_count: int = 0

    def one_way(self) -> list[int]:
        """The arcs that cover each stretch between two seeds once.

        A met arc covers its stretch alone. Otherwise arc a runs from seed s to seed
        e and its reverse (an arc e → s) covers the same stretch (both tracks reached
        the other's seed). Kept: s < e; s = e (a loop with one seed) along +τ only;
        and arcs whose reverse is missing or that failed (e = −1).
        """
        pairs = {
            (s, e)
            for s, e, m in zip(self.starts.tolist(), self.ends.tolist(), self.met, strict=True)
            if not m
        }
        keep = []
        for a, (s, e) in enumerate(zip(self.starts.tolist(), self.ends.tolist(), strict=True)):
            if (
                self.met[a]
                or e < 0
                or s < e
                or (s == e and self.forward[a])
                or (s > e and (e, s) not in pairs)
            ):
                keep.append(a)
        return keep


def _null_vector(jac: NDArray[np.float64]) -> NDArray[np.float64]:
    """Unit null vectors of (A, n−1, n) Jacobians (the last right singular vector)."""
    return np.linalg.svd(jac)[2][:, -1, :]


def _tangent(jac: NDArray[np.float64], prev: NDArray[np.float64]) -> NDArray[np.float64]:
    """Unit null vectors of ``jac`` (A, n−1, n) oriented along ``prev`` (A, n)."""
    t = _null_vector(jac)
    sign = np.sign(np.einsum("ij,ij->i", t, prev))
    return t * np.where(sign == 0, 1.0, sign)[:, None]


def _correct(btask, q_pred, tau):
    """Newton on ``[f(q); τ·(q − q_pred)] = 0`` from ``q_pred``.

    A row is done when ‖f‖ ≤ :data:`NEWTON_TOL` at an iterate, or once a step
    taken from an iterate is below :data:`NEWTON_STOP` in every joint (quadratic
    convergence: the new residual is ≈ its square); its last Jacobian (at that
    iterate, within the step of the result) gives the new tangent.

    Returns:
        ``(q, converged, jac)``: the corrected rows (A, n), converged flags (A,)
        and each row's last Jacobian (A, n − 1, n).
    """
    q = q_pred.copy()
    done = np.zeros(q.shape[0], dtype=bool)
    jac_last = np.zeros((q.shape[0], q.shape[1] - 1, q.shape[1]))
    rows = np.arange(q.shape[0])
    for _ in range(NEWTON_ITERS):
        f, jac = btask.residual_and_jacobian(q[rows])
        jac_last[rows] = jac
        g = np.einsum("ij,ij->i", tau[rows], q[rows] - q_pred[rows])
        m = np.concatenate([jac, tau[rows, None, :]], axis=1)
        rhs = np.concatenate([f, g[:, None]], axis=1)
        with np.errstate(all="ignore"):
            try:
                dq = np.linalg.solve(m, rhs[..., None])[..., 0]
            except np.linalg.LinAlgError:  # a singular system in the block: row by row
                dq = np.stack(
                    [np.linalg.lstsq(a, b, rcond=None)[0] for a, b in zip(m, rhs, strict=True)]
                )
        converged = np.linalg.norm(f, axis=1) <= NEWTON_TOL
        dq[converged] = 0.0  # already on the task: the iterate is the result
        q[rows] -= dq
        fine = np.isfinite(q[rows]).all(axis=1)
        q[rows[~fine]] = q_pred[rows[~fine]]
        finished = fine & (converged | (np.abs(dq).max(axis=1) <= NEWTON_STOP))
        done[rows[finished]] = True
        rows = rows[fine & ~finished]
        if rows.size == 0:
            break
    return q, done, jac_last


def _oriented(jac, prev):
    """Unit null vectors of ``jac`` (A, n−1, n) oriented along ``prev`` (A, n).

    Solves ``[J; prevᵀ] v = e_n`` (the null vector with ``prev · v = 1``); rows
    where that system is singular fall back to the SVD.
    """
    m = np.concatenate([jac, prev[:, None, :]], axis=1)
    e = np.zeros(prev.shape)
    e[:, -1] = 1.0
    with np.errstate(all="ignore"):
        try:
            v = np.linalg.solve(m, e[..., None])[..., 0]
        except np.linalg.LinAlgError:
            return _tangent(jac, prev)
    norm = np.linalg.norm(v, axis=1)
    bad = ~np.isfinite(norm) | (norm == 0)
    v[~bad] /= norm[~bad, None]
    if bad.any():
        v[bad] = _tangent(jac[bad], prev[bad])
    return v


def trace_loops(
    btask,
    seeds: NDArray[np.float64],
    step: float,
    *,
    coarse: float | None = None,
    max_points: int = 200_000,
) -> TracedLoops:
    """Trace the self-motion loops through the seeds, as arcs between seeds (module docstring).

    Args:
        btask: the batched pose task (:class:`~smm_pin.kinematics.batch_task.BatchTask`),
            m = n − 1.
        seeds: configurations on the manifold, (K, n) [rad] (‖f‖ ≤ 1e-10; duplicates
            within 1e-6 rad are traced once).
        step: the resolution [rad]: the seed radius and the side bound scale with it
            (module docstring).
        coarse: the largest distance between consecutive points [rad], at least
            ``step`` (None: ``step``); the caller densifies the arcs to ``step``.
        max_points: points per track at most (a track that reaches it fails).

    Returns:
        The arcs (consecutive points at most ``coarse`` apart), and how many tracks
        failed.
    """
    seeds = np.asarray(seeds, dtype=float).reshape(-1, btask.robot.nq)
    seeds = seeds[distinct(seeds, 1e-6)]
    coarse = step if coarse is None else max(float(coarse), step)
    out = TracedLoops([], step=step, coarse=coarse, seed_count=int(seeds.shape[0]), seeds=seeds)
    k_all = seeds.shape[0]
    if k_all == 0:
        return out
    _, jac = btask.residual_and_jacobian(seeds)
    tau0 = _null_vector(jac)
    tracks = 2 * k_all
    owner = np.repeat(np.arange(k_all), 2)  # track a starts at seed a // 2, along ±τ0
    q = seeds[owner].copy()
    tau = np.concatenate([tau0[:, None], -tau0[:, None]], axis=1).reshape(-1, seeds.shape[1])
    cap = PREDICT_FILL * coarse
    h = np.full(tracks, cap)
    alive = np.ones(tracks, dtype=bool)
    ends = np.full(tracks, -1)
    partner = np.full(tracks, -1)  # the track met on the stretch (its points join ours)
    points: list[list[NDArray[np.float64]]] = [[seeds[owner[a]].copy()] for a in range(tracks)]
    count = np.ones(tracks, dtype=int)
    radius = HIT_FRACTION * step
    index = SeedIndex(seeds)
    reach = coarse * (1.0 + 1e-9)  # the longest chord
    while alive.any():
        rows = np.flatnonzero(alive)
        out.rounds += 1
        q_start = q[rows].copy()
        q_pred = q_start + h[rows, None] * tau[rows]
        q_new, ok, jac = _correct(btask, q_pred, tau[rows])
        ok &= np.linalg.norm(q_new - q_start, axis=1) <= coarse * (1.0 + 1e-9)
        ok &= np.linalg.norm(q_new - q_pred, axis=1) <= MAX_CORRECTION * h[rows]
        tau_new = _oriented(jac, tau[rows])
        # off the line along the mean tangent: ≈ κ′ L³ on a smooth curve; after a jump
        # to another loop passing near with a parallel tangent, the loops' distance
        ok &= side_distance(q_new - q_start, tau[rows] + tau_new) <= MAX_CORRECTION * step
        ok &= np.einsum("ij,ij->i", tau_new, tau[rows]) >= np.cos(MAX_TURN)
        failed_rows = rows[~ok]
        h[failed_rows] *= 0.5
        stuck = failed_rows[h[failed_rows] < MIN_STEP]
        alive[stuck] = False
        out.failed += int(stuck.size)
        moved, q_prev, q_new, tau_new = rows[ok], q_start[ok], q_new[ok], tau_new[ok]
        out.steps += int(moved.size)
        hits = index.hits(q_prev, q_new, radius)  # (A, K)
        hits[np.arange(moved.size), owner[moved]] &= count[moved] >= MIN_CLOSE_STEPS
        hit_any = hits.any(axis=1)
        for i in np.flatnonzero(hit_any):  # the arc ends at the nearest seed it passes
            r = moved[i]
            cand = np.flatnonzero(hits[i])
            gap = np.abs(wrap_to_pi(seeds[cand] - q_prev[i])).max(axis=1)
            ends[r] = int(cand[np.argmin(gap)])
            points[r].append(q_prev[i] + wrap_to_pi(seeds[ends[r]] - q_prev[i]))
            alive[r] = False
        go = np.flatnonzero(~hit_any)
        for i in go:
            points[moved[i]].append(q_new[i])
        count[moved[go]] += 1
        full = moved[go][count[moved[go]] >= max_points]
        alive[full] = False
        out.failed += int(full.size)
        q[moved] = q_new
        tau[moved] = tau_new
        h[moved] = np.minimum(cap, 1.5 * h[moved])
        stepped = np.zeros(tracks, dtype=bool)  # took a step this round
        stepped[moved[go]] = True
        live = rows[alive[rows]]  # tracks from a stretch's two ends stop where they meet
        i, j, drop_i, drop_j = meetings(
            q_start[alive[rows]],
            q[live],
            tau[live],
            radius,
            reach,
            owner[live],
            count[live],
            MIN_CLOSE_STEPS,
            MAX_TURN,
        )
        for a, b, drop_a, drop_b in zip(live[i], live[j], drop_i, drop_j, strict=True):
            ends[a], ends[b], partner[a], partner[b] = owner[b], owner[a], b, a
            alive[a] = alive[b] = False
            for r, drop in ((a, drop_a), (b, drop_b)):  # a last point past the other's
                if drop and len(points[r]) > 1 and stepped[r]:
                    points[r].pop()
    done = np.zeros(tracks, dtype=bool)
    arcs, starts, arc_ends, met, forward = [], [], [], [], []
    for a in range(tracks):
        if done[a]:
            continue
        arc = np.array(points[a])
        b = partner[a]
        if b >= 0:  # our points, then the partner's from where they met back to its seed
            theirs = np.array(points[b])[::-1]
            theirs += arc[-1] + wrap_to_pi(theirs[0] - arc[-1]) - theirs[0]  # unwrapped as ours
            arc = np.concatenate([arc, theirs])
            done[b] = True
        arcs.append(arc)
        starts.append(owner[a])
        arc_ends.append(ends[a])
        met.append(b >= 0)
        forward.append(a % 2 == 0)
    out.arcs = arcs
    out.starts, out.ends = np.array(starts, dtype=np.intp), np.array(arc_ends, dtype=np.intp)
    out.met, out.forward = np.array(met, dtype=bool), np.array(forward, dtype=bool)
    single = {(k, j) for k, j, m in zip(starts, arc_ends, met, strict=True) if not m}
    both = {frozenset((k, j)) for k, j, m in zip(starts, arc_ends, met, strict=True) if m}
    out.unpaired = sum(
        1 for k, j in single if j >= 0 and (j, k) not in single and frozenset((k, j)) not in both
    )
    return out
