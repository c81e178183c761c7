"""The cellular-automata method (Wu, Zhao & Xie 2023, the paper's ref. [11]).

- :func:`cellular_automata` — the method: a sparse hashed grid of joint-space
  cells, seeded from a projected stratified sample, evolved until no new
  occupied cell is found; one representative point per occupied cell.
- :class:`CellGrid` — the grid: cell sides, int64 keys, wrap-aware adjacency.
- :class:`KeyMap` — the vectorised int64 hash map that stores occupied/visited cells.
- :func:`stratified_sample`, :func:`limit_face_sample`, :func:`project_seeds`,
  :func:`miss_probability` — the seeding (box and joint-limit faces) and its
  miss-probability bound.
- :mod:`~smm_pin.ca.stopping` — when seeding stops: strata (the box, every joint-limit
  face, face pairs for r ≥ 2), one rule and one budget (:data:`DEFAULT_SEEDS`) wherever
  the automaton runs, singletons re-examined, the bound in ``info["complete_bound"]``.
"""

from .automaton import DEFAULT_SEEDS, RANK_RTOL, cellular_automata
from .grid import CellGrid
from .keyset import KeyMap
from .seeding import limit_face_sample, miss_probability, project_seeds, stratified_sample

__all__ = [
    "CellGrid",
    "DEFAULT_SEEDS",
    "KeyMap",
    "RANK_RTOL",
    "cellular_automata",
    "limit_face_sample",
    "miss_probability",
    "project_seeds",
    "stratified_sample",
]
