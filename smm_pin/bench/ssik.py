"""``smm bench`` cases of the analytic (ssik) sweep of the Panda, beside CA and hybrid.

The Panda (fingers locked) at the tool pose of its "ready" configuration
(:data:`smm_pin.bench.atlas.PANDA_READY`):

- ``analytic-panda-pose``: pose task, every component, sweep of q7 at
  N = :data:`POSE_N` (its axis holds every fold and limit crossing, refined
  until each joint moves at most a grid step); reports the coverage of a dense
  reference (one-sided Hausdorff distance from the reference to the sweep [rad]).
- ``analytic-panda-pose-ca`` / ``-hybrid``: the cellular automaton (cell 0.1)
  and the hybrid (analytic finder + atlas) on the same task.
- ``analytic-panda-axis``: axis task (tool z axis, joint 7's axis: the exact t
  axis over its circle × q7 at N = :data:`AXIS_N`), with ``-ca`` and ``-hybrid``
  beside it.

The traced classes (xArm7, Gen3, Rizon 4: URDFs written from ssik's kinematics, a
pose from FK of a seeded random in-limit configuration):
``analytic-<arm>-pose`` (the sweep traced from ssik's solutions at N =
:data:`TRACED_N`, step ≈ 0.1 rad) and ``analytic-<arm>-pose-ca`` beside it. The
sweep case reports its resolution: ``max_step_rad``, the largest joint change, and
``max_chord_rad``, the largest distance, between consecutive points of one in-limit
run (both ≤ h = 2π/63; every point of a loop is then within ≈ h/2 of the sweep).

The reference of the coverage figure is independent of the grid: every chart
of ssik evaluated at :data:`REFERENCE_SAMPLES` random values of the redundancy
coordinate (t over its circle and q7 for the axis task), kept where FK holds and inside the
limits. The cases need the optional library ssik (``pip install
'smm_pin[analytic]'``); without it they report ``skipped``.
"""

from __future__ import annotations

import numpy as np

from .runner import benchmark

__all__ = [
    "AXIS_N",
    "POSE_N",
    "REFERENCE_SAMPLES",
    "TRACED_ARMS",
    "TRACED_N",
    "panda_tasks",
    "reference_points",
    "traced_task",
]

#: Sweep resolution of the pose case (uniform q7 values before refinement).
POSE_N = 150
#: Sweep resolution of the axis case (per axis: spin, q7).
AXIS_N = 150
#: Random redundancy values of the coverage reference.
REFERENCE_SAMPLES = 100_000


def panda_tasks():
    """The Panda's pose and axis tasks at the tool pose of the ready configuration."""
    from ..kinematics.tasks import PoseTask
    from .atlas import PANDA_READY, panda_axis_task

    axis = panda_axis_task()
    pose = PoseTask(axis.robot, axis.robot.frame_placement(np.array(PANDA_READY)))
    return pose, axis


def reference_points(task, samples: int = REFERENCE_SAMPLES, seed: int = 0) -> np.ndarray:
    """Every ssik branch at random values of the redundancy coordinates (not a grid).

    Returns:
        Configurations (R, 7) satisfying the task to 1e-10, inside the limits.
    """
    from ..sweep.ssik.plugin import SsikPlugin

    plugin = SsikPlugin().bind(task)
    rng = np.random.default_rng(seed)
    t, _ = plugin.t_axis(2)
    if task.kind == "pose":
        params = rng.uniform(t[0], t[-1], size=(samples, 1))
    elif plugin.spin_free:  # (t over its circle, q7 over its range)
        j = plugin.joint
        lo, hi = task.robot.lower[j], task.robot.upper[j]
        params = np.stack([rng.uniform(t[0], t[-1], samples), rng.uniform(lo, hi, samples)], 1)
    else:
        count = max(1, samples // 2000)  # poses (spin values) × values of t
        spin = np.repeat(rng.uniform(-np.pi, np.pi, count), 2000)
        params = np.stack([spin, rng.uniform(t[0], t[-1], spin.size)], axis=1)
    sol = plugin.solve(np.zeros(0), params)
    return sol.q[sol.valid]


def _skip():
    return (lambda: None), (lambda _r: {"skipped": "ssik is not installed"})


def _sweep_case(kind: str, n: int, refine: bool):
    from ..components.neighbors import coverage_distance
    from ..sweep import sweep
    from ..sweep.ssik.plugin import ssik_available

    if not ssik_available():
        return _skip()
    task = dict(zip(("pose", "axis"), panda_tasks(), strict=True))[kind]
    sweep(task, n=n, refine=refine)  # warm-up: imports, plugin look-up
    ref = reference_points(task)

    def work():
        return sweep(task, n=n, refine=refine)

    def report(result) -> dict:
        cov = coverage_distance(ref, result.q, task.robot.periodic)
        return {
            "points": result.points,
            "components": result.n_components,
            "component_sizes": result.component_sizes,
            "coverage_max_rad": float(cov.max()),
            "coverage_p99_rad": float(np.quantile(cov, 0.99)),
            "reference_points": int(ref.shape[0]),
            "max_task_error": float(task.errors(result.q).max()),
        }

    return work, report


def _other_case(kind: str, method: str):
    from ..sweep.ssik.plugin import ssik_available

    if not ssik_available():
        return _skip()
    task = dict(zip(("pose", "axis"), panda_tasks(), strict=True))[kind]
    if method == "ca":
        from ..ca import cellular_automata

        def work():
            return cellular_automata(task, cell=0.1)

    else:
        from ..hybrid import hybrid

        # the ssik sweep is a complete finder for the pose task only (``auto`` would
        # pick the CA for the axis task): both cases ask for the analytic finder
        n = POSE_N if kind == "pose" else AXIS_N
        hybrid(task, finder="sweep", sweep_n=n)  # warm-up

        def work():
            return hybrid(task, finder="sweep", sweep_n=n)

    def report(result) -> dict:
        return {
            "points": result.points,
            "components": result.n_components,
            "component_sizes": result.component_sizes,
        }

    return work, report


@benchmark("analytic-panda-pose", description=f"Panda pose, ssik sweep N={POSE_N}")
def _pose():
    return _sweep_case("pose", POSE_N, False)


@benchmark("analytic-panda-pose-ca", description="Panda pose, cellular automaton, cell 0.1")
def _pose_ca():
    return _other_case("pose", "ca")


@benchmark("analytic-panda-pose-hybrid", description="Panda pose, hybrid (ssik finder + atlas)")
def _pose_hybrid():
    return _other_case("pose", "hybrid")


@benchmark("analytic-panda-axis", description=f"Panda axis, ssik sweep t × q7, N={AXIS_N}")
def _axis():
    return _sweep_case("axis", AXIS_N, False)


@benchmark("analytic-panda-axis-ca", description="Panda axis, cellular automaton, cell 0.1")
def _axis_ca():
    return _other_case("axis", "ca")


@benchmark("analytic-panda-axis-hybrid", description="Panda axis, hybrid (ssik finder + atlas)")
def _axis_hybrid():
    return _other_case("axis", "hybrid")


#: Arms of the traced (seeded) ssik classes, one per class, with the bench's pose seed.
TRACED_ARMS = {"xarm7": "xarm7_ik", "gen3": "gen3_ik", "rizon4": "rizon4_ik"}
#: Trace step 2π/(N − 1) ≈ 0.1 rad: consecutive points ≤ 0.1 apart, so every point of a
#: loop is within ≈ 0.05 rad of the sweep.
TRACED_N = 64


def traced_task(arm: str, seed: int = 1):
    """A pose task of one traced-class arm: FK of a seeded random in-limit configuration.

    The arm is a URDF written from ssik's kinematics (tool frame ``tool``).
    """
    import tempfile
    from pathlib import Path

    from ..kinematics.catalog import load_robot
    from ..kinematics.tasks import PoseTask
    from ..sweep.ssik.urdf import ssik_arm_urdf

    urdf, _ = ssik_arm_urdf(TRACED_ARMS[arm])
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / f"{arm}.urdf"
        path.write_text(urdf)
        robot = load_robot(str(path), frame="tool")
    rng = np.random.default_rng(seed)
    q = rng.uniform(robot.lower + 0.05, robot.upper - 0.05)
    return PoseTask(robot, robot.frame_placement(q))


def _traced_case(arm: str, method: str):
    from ..sweep.ssik.plugin import ssik_available

    if not ssik_available():
        return _skip()
    task = traced_task(arm)
    if method == "sweep":
        from ..sweep import sweep

        sweep(task, n=TRACED_N)  # warm-up: the plugin look-up (every prebuilt arm)

        def work():
            return sweep(task, n=TRACED_N)

    else:
        from ..ca import cellular_automata

        def work():
            return cellular_automata(task, cell=0.1)

    def report(result) -> dict:
        out = {
            "points": result.points,
            "components": result.n_components,
            "complete": bool(result.info.get("complete")),
            "max_task_error": float(task.errors(result.q).max()) if result.points else 0.0,
        }
        if method == "sweep":  # the resolution: the same (deterministic) layout, untimed
            from ..sweep.ssik.plugin import SsikPlugin

            plug = SsikPlugin().bind(task)
            plug.grid_axes(task.robot, TRACED_N)
            out["max_step_rad"] = plug.max_step
            out["max_chord_rad"] = plug.max_chord
        return out

    return work, report


for _arm in TRACED_ARMS:
    benchmark(
        f"analytic-{_arm}-pose",
        description=f"{_arm} pose, ssik sweep traced from ssik's solutions, N={TRACED_N}",
    )(lambda _arm=_arm: _traced_case(_arm, "sweep"))
    benchmark(f"analytic-{_arm}-pose-ca", description=f"{_arm} pose, cellular automaton, cell 0.1")(
        lambda _arm=_arm: _traced_case(_arm, "ca")
    )
