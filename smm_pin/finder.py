"""The finder: every component of a task's manifold, by a complete method.

Both the hybrid (:mod:`smm_pin.hybrid`) and the atlas's ``--all-components``
(:func:`smm_pin.atlas.all_components`) start from the finder's result: the
analytic sweep where a plugin is a complete finder for the task
(:func:`sweep_applies`), else the cellular automaton. It sits on the methods'
floor, above ``sweep/`` and ``ca/`` and below ``atlas/`` and the hybrid, so
neither of those imports the other to find components.
"""

from __future__ import annotations

from .exceptions import InvalidParameter, InvalidTarget
from .kinematics.tasks import Task
from .manifold import ManifoldSet

__all__ = ["FINDERS", "FINDER_CELL", "find_components", "sweep_applies"]

#: Finder names accepted by :func:`find_components`.
FINDERS = ("auto", "sweep", "ca")
#: Cell side of the CA finder [rad], the same for the hybrid, ``atlas --all-components``
#: and maps (issue 19: the atlas's 0.2 merged components 0.18 rad apart; the CA's link
#: check, :mod:`smm_pin.ca.links`, now separates components closer than its cells).
FINDER_CELL = 0.1


def sweep_applies(task: Task, *, complete: bool = True) -> bool:
    """True when a sweep plugin models the task's robot, frame and task kind.

    Args:
        task: the task.
        complete: ask also that the plugin be a *complete finder* for the task's
            kind (:meth:`~smm_pin.sweep.SweepPlugin.is_complete_finder`), as the
            ``auto`` finder needs; False: any kind the plugin solves.

    Returns:
        Whether the sweep applies.
    """
    from .sweep import find_plugin

    if not isinstance(complete, bool):
        raise InvalidParameter("complete", complete, "True or False")
    plugin = find_plugin(task.robot, task.frame)
    if plugin is None or task.kind not in plugin.task_kinds:
        return False
    # bound to the task: a plugin may be complete for some tasks of a kind only (ssik's
    # axis task when the tool axis is the last joint's axis)
    return plugin.bind(task).is_complete_finder(task.kind) if complete else True


def find_components(
    task: Task,
    finder: str = "auto",
    *,
    sweep_n: int | None = None,
    ca_cell: float = FINDER_CELL,
    ca_seeds: int | None = None,
    progress: bool = False,
    record_clearance: bool = False,
) -> ManifoldSet:
    """Every component of the task's manifold, by a complete method.

    Args:
        task: the task.
        finder: ``sweep``, ``ca``, or ``auto`` (the sweep when it is a complete
            finder for the task, :func:`sweep_applies`, else CA;
            also CA when the sweep refuses the target, e.g. dh5 on its base axis,
            or reports ``complete: false`` there (an exact singularity on the
            ssik sweep's axis), with the reason in ``info["finder_fallback"]``).
        sweep_n: sweep grid points per swept joint (None: the plugin's
            :attr:`~smm_pin.sweep.SweepPlugin.finder_n`, 300 for dh5, 150 for ssik arms).
        ca_cell: cellular-automaton cell side [rad].
        ca_seeds: CA box samples per full round (None: the automaton's
            :data:`~smm_pin.ca.automaton.DEFAULT_SEEDS`, as everywhere; the CA adds
            rounds until its stopping rule holds, :mod:`smm_pin.ca.stopping`).
        progress: progress bar on stderr.
        record_clearance: with a collision model, record the clearance of every
            finder point (one distance query each). False (default): the finder
            only records that its points were checked free
            (:func:`~smm_pin.collision.record.record_checked_free`); the hybrid
            and the atlas need no more, and record the clearance of their own points.

    Returns:
        The finder's result.
    """
    if finder not in FINDERS:
        raise InvalidParameter("finder", finder, f"one of {', '.join(FINDERS)}")
    if not isinstance(record_clearance, bool):
        raise InvalidParameter("record_clearance", record_clearance, "True or False")
    fallback = None
    if finder in ("auto", "sweep") and (finder == "sweep" or sweep_applies(task)):
        from .sweep import find_plugin, sweep

        if sweep_n is None:
            plugin = find_plugin(task.robot, task.frame)
            sweep_n = plugin.finder_n if plugin is not None else 300
        try:
            found = sweep(
                task,
                n=sweep_n,
                cluster="grid",
                progress=progress,
                record_clearance=record_clearance,
            )
        except InvalidTarget as err:
            if finder == "sweep":
                raise
            fallback = f"the sweep refused the target ({err}); the CA found the components"
        else:
            # a sweep that withdrew its completeness at this target (an exact singularity
            # on its axis: ``incomplete_reason``) is no finder for ``auto``
            reason = found.info.get("incomplete_reason")
            if finder == "sweep" or reason is None:
                return found
            fallback = (
                f"the sweep is not complete at this target ({reason}); the CA found the components"
            )
    from .ca.automaton import DEFAULT_SEEDS, cellular_automata

    found = cellular_automata(
        task,
        cell=ca_cell,
        seeds=DEFAULT_SEEDS if ca_seeds is None else ca_seeds,
        progress=progress,
        record_clearance=record_clearance,
    )
    if fallback:
        found.info["finder_fallback"] = fallback
    return found
