"""Every reference kind a scenario can name builds the trajectory it describes."""

import math
import re

import numpy as np
import pytest

from hil.errors import PlanningError, ScenarioError
from hil.scenario.loader import load_scenario
from hil.scenario.reference import build_reference
from planner.csv_io import ReferenceFileError


def _ref(*overrides):
    return build_reference(load_scenario("paper-fig4", list(overrides)))


def test_figure8_is_the_papers():
    ref = _ref()
    t = np.linspace(0.0, 30.0, 7)
    states = [ref.at(float(tk)) for tk in t]
    assert np.allclose([s.x for s in states], 1.1 + 0.7 * np.sin(2 * np.pi * t / 30), atol=1e-9)
    assert np.allclose([s.y for s in states[:-1]], 0.9 + 0.7 * np.sin(4 * np.pi * t[:-1] / 30))


def test_circle_and_line_hold_their_speed_and_curvature():
    circle = _ref("reference.kind=circle", "reference.radius=0.4", "reference.speed=0.2")
    assert np.allclose(circle.v, 0.2) and np.allclose(circle.kappa, 1 / 0.4)
    assert circle.duration == pytest.approx(2 * math.pi * 0.4 / 0.2)
    line = _ref("reference.kind=line", "reference.start=[1, 2, 0.5]", "reference.length=2")
    end = line.at(line.t[-1])
    assert (end.x, end.y) == pytest.approx((1 + 2 * math.cos(0.5), 2 + 2 * math.sin(0.5)))


def test_reverse_flips_speed_and_heading_on_the_same_path():
    fwd, rev = _ref(), _ref("reference.reverse=true")
    assert np.allclose(rev.x, fwd.x) and np.allclose(rev.v, -fwd.v)
    assert np.allclose(np.cos(rev.theta), -np.cos(fwd.theta))


def test_plan_kind_meets_its_limits():
    ref = build_reference(load_scenario("default"))
    assert ref.v[0] == 0.0 and ref.v[-1] == 0.0
    assert np.max(np.abs(ref.v)) <= 1.0 + 1e-9
    assert np.max(np.abs(ref.v) * (1 + np.abs(ref.kappa) * 0.16 / 2)) <= 1.5 + 1e-9


def test_csv_waypoints_are_planned_and_timed_points_taken_as_they_are(tmp_path):
    waypoints = tmp_path / "w.csv"
    waypoints.write_text("x,y\n0,0\n1,0.5\n2,0\n")
    planned = _ref("reference.kind=csv", f"reference.path='{waypoints}'")
    assert planned.v[0] == 0.0 and planned.v[-1] == 0.0
    assert (planned.x[-1], planned.y[-1]) == pytest.approx((2.0, 0.0))
    timed = tmp_path / "t.csv"
    t = np.linspace(0, 10, 51)
    timed.write_text("t,x,y\n" + "".join(f"{a},{0.1 * a},{0.05 * a}\n" for a in t))
    ref = _ref("reference.kind=csv", f"reference.path='{timed}'")
    assert ref.duration == pytest.approx(10.0)
    assert np.allclose(ref.v, math.hypot(0.1, 0.05))


def test_csv_errors_name_the_file(tmp_path):
    missing = tmp_path / "none.csv"
    with pytest.raises(ScenarioError, match=r"none\.csv"):
        _ref("reference.kind=csv", f"reference.path='{missing}'")
    bad = tmp_path / "bad.csv"
    bad.write_text("x,y\n0,0\n1,oops\n")
    with pytest.raises(ReferenceFileError, match=r"bad\.csv:3"):
        _ref("reference.kind=csv", f"reference.path='{bad}'")
    back = tmp_path / "back.csv"
    back.write_text("x,y\n0,0\n1,0\n0,0\n")  # out and back on itself: no path to plan
    with pytest.raises(PlanningError, match=rf"^{re.escape(str(back))}: .* reverses direction"):
        _ref("reference.kind=csv", f"reference.path='{back}'")


def test_a_timed_reference_faster_than_the_speed_limit_is_refused(tmp_path):
    timed = tmp_path / "fast.csv"
    timed.write_text("t,x,y\n0,0,0\n0.1,1,0\n0.2,2,0\n")  # 10 m/s
    with pytest.raises(ScenarioError, match=r"fast\.csv: the timed reference reaches 10 m/s .*"
                       r"above reference\.plan\.v_max = 1 m/s"):  # fmt: skip
        _ref("reference.kind=csv", f"reference.path='{timed}'")
    assert _ref("reference.kind=csv", f"reference.path='{timed}'", "reference.plan.v_max=10.5")
