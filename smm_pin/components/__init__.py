"""Analysis of point sets on the manifolds: which points belong to which component.

- :mod:`.clustering` — DBSCAN with a wrap-aware metric, and the estimators built on it.
- :mod:`.grid_graph` — components of a sweep's grid, linear in the grid size.
- :mod:`.union_find` — face-connected regions of a grid and components of a graph, in NumPy.
- :mod:`.labels` — component labels: stable order by size, the noise rule.
- :mod:`.matching` — matching the components of two results.
- :mod:`.neighbors` — neighbour search that respects angle wrap-around.
- :mod:`.unseen` — the Good–Turing estimate of the unseen mass behind ``complete``.

Nothing is imported here: import the module you need.
"""
