"""Issue 19, part 4: manifolds of dimension r > 3 are refused before any work, in one line."""

import time

import numpy as np
import pytest

import smm_pin
from smm_pin.atlas import all_components, build_atlas
from smm_pin.ca import cellular_automata
from smm_pin.cli.main import main
from smm_pin.exceptions import ManifoldTooLarge
from smm_pin.hybrid import hybrid
from smm_pin.validation import MAX_COVERED_DIMENSION


def test_position_task_on_a_7dof_arm_is_refused(panda):
    task = smm_pin.PositionTask(panda, [0.3, 0.0, 0.5])
    assert task.redundancy == 4 > MAX_COVERED_DIMENSION
    for run in (
        lambda: cellular_automata(task),
        lambda: all_components(task),
        lambda: build_atlas(task, np.zeros(7)),
        lambda: hybrid(task),
    ):
        t0 = time.perf_counter()
        with pytest.raises(ManifoldTooLarge, match=r"r = 4: .*--task pose or --task axis"):
            run()
        assert time.perf_counter() - t0 < 1.0  # refused before any work starts


@pytest.mark.parametrize("command", ["atlas", "ca", "hybrid"])
def test_cli_refusal_is_one_line_exit_2(command, capsys):
    code = main([command, "panda", "--target", "0.3", "0", "0.5"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1
    assert "4-dimensional" in err and "--lock" in err and "Traceback" not in err


def test_r3_is_still_accepted(ur5):
    task = smm_pin.PositionTask(ur5, ur5.frame_position(np.full(6, 0.3)))
    assert task.redundancy == 3
    r = build_atlas(task, np.full(6, 0.3), max_charts=5)
    assert r.points >= 1
