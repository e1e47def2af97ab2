"""Sweep plans: the --vary grammar, the grid product, run numbering, seeds and uniform draws."""

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from hil.errors import ScenarioError
from hil.scenario.loader import load_scenario
from hil.sweep.plan import GridAxis, SweepError, SweepPlan, UniformAxis, make_plan, parse_vary


@pytest.mark.parametrize(
    ("item", "axis"),
    [
        ("controller.zeta=0.5,0.7", GridAxis("controller.zeta", ("0.5", "0.7"))),
        ("controller.zeta=0.6", GridAxis("controller.zeta", ("0.6",))),
        ("controller.kind=klancar, kanayama", GridAxis("controller.kind", ("klancar", "kanayama"))),
        (
            "robot.initial_pose=[1.1, 0.8, 0.0],[1.0, 0.9, 0.5]",
            GridAxis("robot.initial_pose", ("[1.1, 0.8, 0.0]", "[1.0, 0.9, 0.5]")),
        ),
        ('description="a,b","c:d"', GridAxis("description", ('"a,b"', '"c:d"'))),
        ("reference.path=C:/refs/a.csv", GridAxis("reference.path", ("C:/refs/a.csv",))),
        ("sensor.sigma_xy=0.001:0.01", UniformAxis("sensor.sigma_xy", 0.001, 0.01)),
        ("sensor.latency=0:1", UniformAxis("sensor.latency", 0.0, 1.0)),
        ("reference.plan.knots=0:3:4", GridAxis("reference.plan.knots", ("0", "1", "2", "3"))),
        ("controller.omega_n=3.0:1.0:3", GridAxis("controller.omega_n", ("3.0", "2.0", "1.0"))),
        (  # 12 significant digits, not linspace's 0.30000000000000004
            "controller.zeta=0.2:0.8:7",
            GridAxis("controller.zeta", ("0.2", "0.3", "0.4", "0.5", "0.6", "0.7", "0.8")),
        ),
        (  # points closer than 12 digits keep every digit
            "run.duration=100:100.0000000001:3",
            GridAxis("run.duration", ("100.0", "100.00000000005", "100.0000000001")),
        ),
    ],
)
def test_vary_grammar(item, axis):
    assert parse_vary(item) == axis


@pytest.mark.parametrize(
    ("item", "expected"),
    [
        ("controller.zeta=0.2:0.8:4", [0.2, 0.4, 0.6, 0.8]),
        ("reference.plan.knots=0:3:3", [0.0, 1.5, 3.0]),  # not whole steps: floats
        ("sensor.latency=0:0.1:5", [0.0, 0.025, 0.05, 0.075, 0.1]),
    ],
)
def test_evenly_spaced_axis_includes_both_ends(item, expected):
    axis = parse_vary(item)
    values = [float(v) for v in axis.values]
    assert values == pytest.approx(expected, abs=1e-15)
    assert (values[0], values[-1]) == (expected[0], expected[-1])


def test_grid_values_are_valid_overrides_of_their_key():
    for item in ("controller.zeta=0.2:0.8:4", "reference.plan.knots=0:3:4"):
        axis = parse_vary(item)
        key = axis.key
        section, name = key.rsplit(".", 1)
        for text in axis.values:
            s = load_scenario("paper-fig4", [f"{key}={text}"])
            node = s
            for part in section.split("."):
                node = getattr(node, part)
            assert getattr(node, name) == pytest.approx(float(text))


@pytest.mark.parametrize(
    ("item", "match"),
    [
        ("controller.zeta", "expected KEY="),
        ("=0.5", "expected KEY="),
        (
            "controller.zet=0.5,0.7",
            r"unknown key 'controller.zet' \(did you mean 'controller.zeta'\?\)",
        ),
        ("controller.zeta=", "empty value"),
        ("controller.zeta=0.5,,0.7", "empty value"),
        ("controller.zeta=0.8:0.2", "A < B, got 0.8 >= 0.2"),
        ("controller.zeta=0.5:0.5", "A < B"),
        ("controller.zeta=0.2:0.8:1", "integer N >= 2, got 1"),
        ("controller.zeta=0.2:0.8:2.5", "integer N >= 2, got 2.5"),
        ("controller.zeta=0.2:inf", "finite"),
    ],
)
def test_malformed_vary_is_named(item, match):
    with pytest.raises(SweepError, match=match):
        parse_vary(item)


def test_make_plan_checks_before_running():
    with pytest.raises(ScenarioError, match="unknown scenario"):
        make_plan("paper-fig5", [], [], 1)
    with pytest.raises(SweepError, match=r"run\.seed"):
        make_plan("paper-fig4", [], ["run.seed=1,2"], 1)
    with pytest.raises(SweepError, match="varied twice"):
        make_plan("paper-fig4", [], ["controller.zeta=0.5", "controller.zeta=0.1:0.9"], 1)
    with pytest.raises(SweepError, match="got 0"):
        make_plan("paper-fig4", [], [], 0)
    assert make_plan("paper-fig4", ["run.seed=41"], [], 3).base_seed == 41


axis_values = st.lists(st.integers(0, 99).map(str), min_size=1, max_size=4, unique=True)


@given(
    grid=st.lists(axis_values, min_size=0, max_size=3),
    n_uniform=st.integers(0, 2),
    runs=st.integers(1, 4),
    base_seed=st.integers(0, 2**31),
)
def test_runs_enumerate_grid_times_replicates_with_shared_seeds_and_draws(
    grid, n_uniform, runs, base_seed
):
    axes = [GridAxis(f"g{i}", tuple(v)) for i, v in enumerate(grid)]
    axes += [UniformAxis(f"u{i}", -1.0 + i, 2.0 + i) for i in range(n_uniform)]
    plan = SweepPlan("paper-fig4", ("run.duration=1",), tuple(axes), runs, base_seed)
    specs = plan.run_specs()
    points = plan.points()
    assert len(points) == math.prod(len(v) for v in grid)
    assert len(specs) == plan.total == runs * len(points)
    assert [s.run for s in specs] == list(range(len(specs)))
    assert {(s.point, s.replicate) for s in specs} == {
        (p, r) for p in range(len(points)) for r in range(runs)
    }
    for s in specs:
        assert s.run == s.point * runs + s.replicate
        assert s.seed == base_seed + s.replicate
        assert list(s.params) == plan.keys
        assert {k: s.params[k] for k in points[s.point]} == points[s.point]
        overrides = s.overrides(plan.overrides)
        assert overrides[0] == "run.duration=1" and overrides[-1] == f"run.seed={s.seed}"
        for axis in axes[len(grid) :]:
            assert axis.low <= float(s.params[axis.key]) < axis.high
    # the first grid axis varies slowest
    if grid:
        assert [p["g0"] for p in points[:: len(points) // len(grid[0])]] == list(grid[0])
    # common random numbers: a replicate draws the same values at every grid point
    for axis in axes[len(grid) :]:
        by_replicate = {}
        for s in specs:
            by_replicate.setdefault(s.replicate, set()).add(s.params[axis.key])
        assert all(len(v) == 1 for v in by_replicate.values())
        assert len({next(iter(v)) for v in by_replicate.values()}) == runs
    assert plan.run_specs() == specs


@given(base_seed=st.integers(0, 2**31))
def test_uniform_draws_depend_on_the_base_seed_and_the_key(base_seed):
    a = UniformAxis("sensor.sigma_xy", 0.0, 1.0)
    b = UniformAxis("sensor.sigma_theta", 0.0, 1.0)
    assert a.draw(base_seed, 0) == a.draw(base_seed, 0)
    assert a.draw(base_seed, 0) != a.draw(base_seed + 1, 0)
    assert a.draw(base_seed, 0) != b.draw(base_seed, 0)


def test_uniform_draws_are_uniform():
    axis = UniformAxis("sensor.sigma_xy", 2.0, 4.0)
    draws = [axis.draw(7, r) for r in range(4000)]
    assert min(draws) >= 2.0 and max(draws) < 4.0
    # mean and variance of U(2, 4): 3 and 1/3; 4000 draws put 5-sigma bands at ~0.05 and ~0.02
    mean = sum(draws) / len(draws)
    var = sum((d - mean) ** 2 for d in draws) / len(draws)
    assert abs(mean - 3.0) < 0.05
    assert abs(var - 1.0 / 3.0) < 0.02
