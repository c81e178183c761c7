"""Waypoints sampled on a Dask cluster give the same plan as in this process."""

from __future__ import annotations

import numpy as np
import plan_reference as ref
import pytest

from smm_pin import InvalidParameter, Robot, load_robot, plan
from smm_pin.sweep import register_plugin, unregister_plugin

#: the open line of tests/test_plan.py
LINE = np.array([0.75, -0.2, 0.7]) + np.linspace(0.0, 1.0, 13)[:, None] * np.array(
    [-0.2, 0.45, 0.2]
)


@pytest.fixture(scope="module", autouse=True)
def yaw3r_plugin():
    register_plugin(ref.Yaw3RPlugin())
    yield
    unregister_plugin(ref.Yaw3RPlugin.name)


def test_a_cluster_gives_the_same_plan(tmp_path):
    distributed = pytest.importorskip("distributed")
    urdf = tmp_path / "yaw3r.urdf"
    urdf.write_text(ref.arm_urdf())
    robot = load_robot(str(urdf), frame="ee")
    serial = plan(robot, "position", LINE, max_step=0.1)
    # threads in this process: the workers see the test's sweep plugin
    with (
        distributed.LocalCluster(
            n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        on_cluster = plan(robot, "position", LINE, max_step=0.1, scheduler=client)
    assert serial.feasible and on_cluster.feasible
    assert on_cluster.components_per_waypoint == serial.components_per_waypoint
    np.testing.assert_allclose(on_cluster.q, serial.q, atol=1e-12)
    assert on_cluster.cost == pytest.approx(serial.cost, rel=1e-12)


def test_a_robot_no_worker_can_load_is_refused_before_connecting():
    arm = Robot.from_urdf_string(ref.arm_urdf(), frame="ee")
    with pytest.raises(InvalidParameter, match="cannot load"):
        plan(arm, "position", LINE, max_step=0.1, scheduler="tcp://127.0.0.1:9")
