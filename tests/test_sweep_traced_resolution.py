"""The resolution promise of the traced ssik sweep (xArm7, Gen3, Rizon 4), checked on its points.

The sweep traces each self-motion loop at up to 2.5 h and densifies it to h = 2π/(N − 1)
(``smm_pin.sweep.ssik.densify``); its promise: consecutive points of every in-limit run at
most h apart (distance, so in every joint), every point on the task. These tests check the
promise on the points themselves (not on the sweep's own figure), that a chord's midpoint
projects within ≈ h/2 of its ends (consecutive points are neighbours on the loop, not a
jump), that a step which cannot be bridged is reported, and that a track stopped at a
singular point loses nothing: the other track of each stretch goes on to the seed.
Targets are FK of seeded random in-limit configurations.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from reference import random_reachable

import smm_pin
from smm_pin.components.neighbors import WrappedKDTree, coverage_distance
from smm_pin.kinematics.angles import wrap_to_pi
from smm_pin.kinematics.batch_task import newton_project
from smm_pin.sweep import sweep
from smm_pin.sweep.ssik import trace
from smm_pin.sweep.ssik.densify import densify_arcs
from smm_pin.sweep.ssik.plugin import SsikPlugin
from smm_pin.sweep.ssik.urdf import ssik_arm_urdf

pytest.importorskip("ssik")

ARMS = ("xarm7_ik", "gen3_ik", "rizon4_ik")
N = 64
H = 2.0 * math.pi / (N - 1)


@pytest.fixture(scope="module")
def robots(tmp_path_factory):
    folder = tmp_path_factory.mktemp("traced_arms")
    out = {}
    for name in ARMS:
        urdf, _ = ssik_arm_urdf(name)
        path = folder / f"{name}.urdf"
        path.write_text(urdf)
        out[name] = smm_pin.load_robot(str(path), frame="tool")
    return out


def pose_task(robot, seed: int) -> smm_pin.PoseTask:
    return smm_pin.PoseTask(robot, robot.frame_placement(random_reachable(robot, seed)))


@pytest.mark.parametrize("name", ARMS)
def test_every_run_steps_at_most_h(robots, name):
    robot = robots[name]
    task = pose_task(robot, 7)
    plug = SsikPlugin().bind(task)
    result = sweep(task, n=N, plugin=plug)
    layout = plug.layout
    assert layout.traced.coarse > H  # traced coarser than h, densified to it
    runs = [r for r in layout.runs if r.shape[0] > 1]
    assert runs and sum(r.shape[0] for r in layout.runs) == result.points
    steps = np.concatenate([wrap_to_pi(np.diff(r, axis=0)) for r in runs])
    assert np.abs(steps).max() <= H * (1 + 1e-9)  # every joint
    assert np.linalg.norm(steps, axis=1).max() <= H * (1 + 1e-9)  # and the distance
    assert layout.wide_steps == 0
    assert layout.max_step == pytest.approx(np.abs(steps).max())
    every = np.concatenate(layout.runs)
    assert task.errors(every).max() <= 1e-10
    assert robot.within_limits(every, tol=1e-12).all()
    # each step's chord midpoint projects onto the task within ≈ h/2 of an end (the two
    # points are neighbours on one loop; a jump between loops would leave it far)
    a = np.concatenate([r[:-1] for r in runs])
    b = np.concatenate([r[1:] for r in runs])
    mid = a + 0.5 * wrap_to_pi(b - a)
    proj = newton_project(plug.btask, mid, tol=1e-13, max_distance=H, clip=False)
    assert proj.converged.all()
    near = np.minimum(
        np.linalg.norm(wrap_to_pi(proj.q - a), axis=1),
        np.linalg.norm(wrap_to_pi(proj.q - b), axis=1),
    )
    assert near.max() <= 0.5 * H + 0.01


def test_a_step_that_cannot_be_bridged_is_reported(robots):
    """Two points of different components, far apart: no chord point projects near the
    chord, so the step stays wide and is counted, never left silently."""
    task = pose_task(robots["xarm7_ik"], 1)
    plug = SsikPlugin().bind(task)
    result = sweep(task, n=N, plugin=plug)
    assert result.n_components >= 2
    p = result.q[result.component == 0][0]
    others = result.q[result.component == 1]
    q = others[np.argmax(np.linalg.norm(wrap_to_pi(others - p), axis=1))]
    dense = densify_arcs(plug.btask, [np.stack([p, p + wrap_to_pi(q - p)])], H)
    assert dense.wide >= 1 and dense.widest > H
    # and a traced arc is densified whole, ends kept
    traced = trace.trace_loops(plug.btask, plug.seeds, H, coarse=2.5 * H)
    arcs = [traced.arcs[a] for a in traced.one_way()]
    dense = densify_arcs(plug.btask, arcs, H)
    assert dense.wide == 0 and dense.widest <= H * (1 + 1e-9) and dense.added > 0
    for before, after in zip(arcs, dense.arcs, strict=True):
        assert np.array_equal(after[0], before[0]) and np.array_equal(after[-1], before[-1])
    assert task.errors(np.concatenate(dense.arcs)).max() <= 1e-10


def test_a_track_stopped_at_a_singular_point_loses_nothing(robots, monkeypatch):
    """Both tracks of one seed are made to fail at their first step (as at a singular
    point): the tracks of its neighbours on the loop go on to it, so the components and
    the coverage are those of the unforced sweep, and the failure is reported."""
    task = pose_task(robots["rizon4_ik"], 1)
    plain = SsikPlugin().bind(task)
    expected = sweep(task, n=N, plugin=plain)
    seed = plain.layout.traced.seeds[0]
    correct = trace._correct

    def failing(btask, q_pred, tau):
        q, ok, jac = correct(btask, q_pred, tau)
        off = q_pred - seed  # a prediction from the seed lies on its tangent line
        side = off - np.einsum("ij,ij->i", off, tau)[:, None] * tau
        ok[np.linalg.norm(side, axis=1) < 1e-12] = False
        return q, ok, jac

    monkeypatch.setattr(trace, "_correct", failing)
    plug = SsikPlugin().bind(task)
    result = sweep(task, n=N, plugin=plug)
    traced = plug.layout.traced
    assert traced.failed == 2
    assert any("stopped at a singular point" in w for w in result.info["warnings"])
    # the stretches on both sides of seed 0 were traced to it from their other ends
    into = (traced.ends == 0) & (traced.starts != 0)
    assert into.sum() >= 2 and not traced.met[into].any()
    assert result.n_components == expected.n_components
    _, nearest = WrappedKDTree(result.q, task.robot.periodic).query(expected.q)
    pairs = set(zip(expected.component.tolist(), result.component[nearest].tolist(), strict=True))
    assert len(pairs) == expected.n_components
    assert coverage_distance(expected.q, result.q, task.robot.periodic).max() <= 0.5 * H + 0.01
    assert plug.layout.max_chord <= H * (1 + 1e-9)
