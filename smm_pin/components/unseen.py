"""How much of the manifold a sample-based finder may still have missed.

Methods that find components from samples (the cellular automaton's seeds, the
atlas's random starts) count, for every component found, how many samples
landed on it (its *hits*). Good (1953), after Turing: with N samples in all and
N1 of them on components hit exactly once, the probability that the next sample
lands on a component not yet seen is estimated by

    U = N1 / N,

the *unseen mass*. A finder keeps sampling until U ≤ a stated bound; only then
may it say ``complete: true``. The estimate is about the sampling distribution
(the Newton basins of the components), not their size on the manifold: a
component whose basin holds a fraction v of the sampling distribution is missed
by N further samples with probability (1 − v)^N, so the bound is stated beside
the sample count in every result (:func:`completeness_summary`).

Zero samples give U = 1 (nothing is known); samples that found nothing (an
unreachable target) give U = 0 with zero components: every sample failed in
the same way, and the method reports ``empty_reason`` instead.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..exceptions import InvalidParameter

__all__ = ["DEFAULT_UNSEEN_BOUND", "completeness_summary", "good_turing_unseen"]

#: Default bound on the Good–Turing unseen mass for ``complete: true``.
DEFAULT_UNSEEN_BOUND = 0.01


def good_turing_unseen(hits: Sequence[int] | np.ndarray, n_samples: int | None = None) -> float:
    """The Good–Turing estimate of the unseen probability mass.

    Args:
        hits: samples that landed on each component found, shape (K,), each ≥ 0.
        n_samples: samples that landed on any component; defaults to ``sum(hits)``.
            Samples that failed to converge are not counted.

    Returns:
        U = (components hit exactly once) / n_samples, in [0, 1]; 1.0 when
        ``n_samples`` is 0 and components were found, 0.0 when nothing was hit.
    """
    h = np.asarray(hits, dtype=np.int64).ravel()
    if h.size and h.min() < 0:
        raise InvalidParameter("hits", h.tolist(), "counts >= 0")
    total = int(h.sum()) if n_samples is None else int(n_samples)
    if total < int(h.sum()):
        raise InvalidParameter("n_samples", total, f"an integer >= sum(hits) = {int(h.sum())}")
    if total == 0:
        return 1.0 if h.size else 0.0
    return float(np.count_nonzero(h == 1)) / float(total)


def completeness_summary(
    hits: Sequence[int] | np.ndarray,
    *,
    bound: float = DEFAULT_UNSEEN_BOUND,
    n_samples: int | None = None,
) -> dict:
    """The completeness fields a sample-based finder reports.

    Args:
        hits: samples on each component, shape (K,).
        bound: the unseen-mass bound U must meet for ``complete``.
        n_samples: samples that landed on a component (default ``sum(hits)``).

    Returns:
        ``{"component_hits", "samples", "unseen_mass", "unseen_bound", "complete"}``
        with ``complete`` true only when U ≤ bound.
    """
    if not 0.0 < bound < 1.0:
        raise InvalidParameter("unseen bound", bound, "a number in (0, 1)")
    h = np.asarray(hits, dtype=np.int64).ravel()
    total = int(h.sum()) if n_samples is None else int(n_samples)
    u = good_turing_unseen(h, total)
    return {
        "component_hits": [int(v) for v in h],
        "samples": total,
        "unseen_mass": u,
        "unseen_bound": float(bound),
        "complete": bool(u <= bound),
    }
