"""The contract under random input: a result that satisfies its task, or an SmmError.

Hypothesis feeds random URDF fragments to the loader, and random targets and
parameters (sensible, absurd and of the wrong type) to the methods. Nothing
else may come out: no TypeError, no NumPy error, no result whose points miss
the task. Small ``max_examples``, derandomized, so the run is quick and repeatable.
"""

import math

import numpy as np
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from smm_pin import PositionTask, Robot, SmmError, build_atlas, cellular_automata, load_robot
from smm_pin.sweep import sweep

SETTINGS = settings(
    max_examples=40,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)
#: Largest task error accepted on a returned point [m].
TOL = 1e-9

numbers = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(-3, 3),
    st.sampled_from([0.0, -0.0, 1e-300, -1e-300, 1e308, 2 * math.pi]),
)
attribute = st.one_of(
    st.lists(numbers, min_size=0, max_size=4).map(lambda v: " ".join(repr(x) for x in v)),
    st.sampled_from(["", "x", "1 2 3", "0 0 0", "0 0 1", "nan 0 1", "1e400 0 0"]),
)


def mostly(valid, invalid, odds: int = 3):
    """``valid`` ``odds`` times to one ``invalid``: most examples reach the method's result."""
    return st.sampled_from([True] * odds + [False]).flatmap(lambda ok: valid if ok else invalid)


def triple(lo: float, hi: float):
    return st.lists(st.floats(lo, hi), min_size=3, max_size=3).map(
        lambda v: " ".join(repr(x) for x in v)
    )


@st.composite
def urdf_fragments(draw):
    """A chain of random joints with random types, axes, limits and origins; maybe corrupted."""
    n = draw(mostly(st.integers(1, 6), st.just(0)))
    # every attribute is broken once in 25: a chain of a few joints loads about half the time
    kind_of = mostly(
        st.sampled_from(["revolute", "continuous", "prismatic", "fixed"]),
        st.sampled_from(["floating", "planar", "bogus", ""]),
        odds=24,
    )
    bound = st.floats(-4, 4)
    limits = mostly(
        st.tuples(bound, bound).map(lambda b: f'lower="{min(b)!r}" upper="{max(b)!r}"'),
        st.tuples(attribute, attribute).map(lambda b: f'lower="{b[0]}" upper="{b[1]}"'),
        odds=24,
    )
    links = "".join(f'<link name="l{i}"/>' for i in range(n + 1))
    parts = [f'<robot name="r">{links}']
    for i in range(n):
        limit = f'<limit {draw(limits)} effort="1" velocity="1"/>'
        if not draw(mostly(st.just(True), st.just(False))):
            limit = ""
        parent = draw(mostly(st.just(f"l{i}"), st.just("nowhere"), odds=24))
        origin = draw(mostly(triple(-0.5, 0.5), attribute, odds=24))
        axis = draw(mostly(triple(-1, 1), attribute, odds=24))
        parts.append(
            f'<joint name="j{i}" type="{draw(kind_of)}"><parent link="{parent}"/>'
            f'<child link="l{i + 1}"/><origin xyz="{origin}"/>'
            f'<axis xyz="{axis}"/>{limit}</joint>'
        )
    parts.append("</robot>")
    text = "".join(parts)
    if not draw(mostly(st.just(True), st.just(False), odds=7)):
        text = text[: draw(st.integers(0, len(text)))]  # truncated XML
    return text


@SETTINGS
@given(urdf_fragments())
def test_urdf_loader_contract(text):
    try:
        robot = Robot.from_urdf_string(text)
    except SmmError as err:
        event(type(err).__name__)
        return
    event("robot")
    assert robot.nq >= 1
    assert np.all(robot.lower <= robot.upper)
    assert np.all(np.isfinite(robot.lower)) and np.all(np.isfinite(robot.upper))
    q = robot.random_configurations(3, np.random.default_rng(0))
    assert np.all(robot.within_limits(q))
    for row in q:
        assert np.all(np.isfinite(robot.frame_position(row)))


reachable = st.tuples(st.floats(0.05, 0.9), st.floats(-math.pi, math.pi), st.floats(-0.6, 0.6))
targets = mostly(
    reachable.map(lambda t: [t[0] * math.cos(t[1]), t[0] * math.sin(t[1]), t[2]]),
    st.one_of(
        st.lists(numbers, min_size=0, max_size=5),
        st.sampled_from(["abc", None, [[0.2, 0, 0.3]], {"x": 1}]),
    ),
)


def _satisfies(task, result) -> None:
    """Every point of the result satisfies the task and the joint limits."""
    event(f"result with {'some' if result.points else 'no'} points")
    if result.points:
        assert np.max(task.errors(result.q)) <= TOL
        assert np.all(task.robot.within_limits(result.q))
    assert result.component.shape == (result.points,)


@SETTINGS
@given(
    target=targets,
    n=mostly(st.integers(2, 60), st.sampled_from([-2, 0, 1, 1.5, "10", None, True, 10**6])),
    cluster=mostly(st.sampled_from(["grid", "dbscan", "none"]), st.sampled_from(["kmeans", 3])),
)
def test_sweep_contract(dh5, target, n, cluster):
    try:
        task = PositionTask(dh5, target)
        result = sweep(task, n=n, cluster=cluster)
    except SmmError as err:
        event(type(err).__name__)
        return
    _satisfies(task, result)


@SETTINGS
@given(
    target=targets,
    sigma=mostly(st.floats(0.2, 1.5), st.one_of(numbers, st.just("a"))),
    epsilon=mostly(st.floats(0.02, 0.2), numbers),
    theta=mostly(st.floats(0.3, 1.5), numbers),
    seed=mostly(
        st.one_of(st.none(), st.lists(st.floats(-3, 3), min_size=5, max_size=5)),
        st.sampled_from(["q", [0.1], [math.nan] * 5]),
    ),
)
def test_atlas_contract(dh5, target, sigma, epsilon, theta, seed):
    try:
        task = PositionTask(dh5, target)
        result = build_atlas(
            task, seed, sigma=sigma, epsilon=epsilon, theta=theta, max_charts=30, starts=5
        )
    except SmmError as err:
        event(type(err).__name__)
        return
    _satisfies(task, result)


@settings(SETTINGS, max_examples=20)
@given(
    target=targets,
    cell=mostly(st.floats(0.35, 1.0), st.one_of(numbers, st.sampled_from(["a", [0.5, 0.5]]))),
    seeds=mostly(st.integers(1, 64), st.sampled_from([-1, 0, 10**9, 2.5])),
)
def test_ca_contract(dh5, target, cell, seeds):
    try:
        task = PositionTask(dh5, target)
        result = cellular_automata(task, cell=cell, seeds=seeds, max_cells=3000)
    except SmmError as err:
        event(type(err).__name__)
        return
    _satisfies(task, result)


def test_load_robot_refuses_bad_names():
    # the loader's other input: names, paths, wrong types
    for bad in (5, "", "nope", "/no/such.urdf", None):
        try:
            load_robot(bad)
        except SmmError:
            continue
        raise AssertionError(f"load_robot({bad!r}) did not raise")


@st.composite
def urdf_trees(draw):
    """A random tree: branches, mimic joints, fixed-only frames, sometimes a loop or a twin.

    Returns the URDF text, the joints to lock, and the names of the mimic joints.
    """
    n = draw(st.integers(1, 6))
    kinds = st.sampled_from(["revolute", "revolute", "continuous", "prismatic"])
    lines = ['<robot name="tree"><link name="l0"/>']
    joints, mimics = [], []
    for i in range(1, n + 1):
        parent = draw(mostly(st.just(i - 1), st.integers(0, i - 1), odds=2))  # branches
        lo, hi = sorted(draw(st.tuples(st.floats(-3, 3), st.floats(-3, 3))))
        hi = draw(mostly(st.just(hi + 0.1), st.just(lo), odds=8))  # lower == upper, rarely
        limit = f'<limit lower="{lo!r}" upper="{hi!r}" effort="1" velocity="1"/>'
        limit = draw(mostly(st.just(limit), st.just(""), odds=8))  # no <limit>, rarely
        mimic = ""
        if joints and draw(mostly(st.just(False), st.just(True), odds=4)):
            leader = draw(mostly(st.sampled_from(joints), st.just("ghost"), odds=4))
            mimic = f'<mimic joint="{leader}" multiplier="1"/>'
            mimics.append(f"j{i}")
        axis = draw(st.sampled_from(["1 0 0", "0 1 0", "0 0 1", "0.6 0.8 0"]))
        child = draw(mostly(st.just(f"l{i}"), st.sampled_from(["l0", "l1"]), odds=24))  # loops
        lines.append(
            f'<link name="l{i}"/><joint name="j{i}" type="{draw(kinds)}">'
            f'<parent link="l{parent}"/><child link="{child}"/><origin xyz="0 0.05 0.2"/>'
            f'<axis xyz="{axis}"/>{limit}{mimic}</joint>'
        )
        joints.append(f"j{i}")
    for k in range(draw(st.integers(0, 2))):  # frames fixed to the base or to a link
        at = draw(st.integers(0, n))
        lines.append(
            f'<link name="f{k}"/><joint name="fix{k}" type="fixed"><parent link="l{at}"/>'
            f'<child link="f{k}"/><origin xyz="0.1 0 0"/></joint>'
        )
    lines.append("</robot>")
    locked = draw(st.lists(st.sampled_from(joints), unique=True, max_size=max(0, n - 1)))
    return "".join(lines), locked, mimics


@settings(SETTINGS, max_examples=30)
@given(urdf_trees(), st.integers(0, 20))
def test_urdf_tree_contract(case, pick):
    """A tree loads as a robot every joint of which moves its tool, with no free mimic
    joint and no joint stuck at lower == upper, or is refused with an SmmError; a task on
    any frame is built only when every joint moves that frame."""
    text, locked, mimics = case
    try:
        robot = Robot.from_urdf_string(text, locked_joints=locked)
    except SmmError as err:
        event(type(err).__name__)
        return
    event("robot")
    model = robot.model
    assert not set(mimics) & set(robot.joint_names)  # a mimic joint is never free
    assert np.all(robot.lower < robot.upper)
    tool = model.frames[robot.frame_id()]
    assert set(model.supports[tool.parentJoint]) == set(range(model.njoints))
    frame = robot.frames[pick % len(robot.frames)]
    target = robot.frame_position(robot.reference_configuration(), frame)
    try:
        PositionTask(robot, target, frame=frame)
    except SmmError as err:
        event(f"task: {type(err).__name__}")
        moved = set(model.supports[model.frames[robot.frame_id(frame)].parentJoint])
        assert moved != set(range(model.njoints)) or robot.nq <= 3
        return
    moved = set(model.supports[model.frames[robot.frame_id(frame)].parentJoint])
    assert moved == set(range(model.njoints))  # every joint moves the task frame
