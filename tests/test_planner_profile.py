"""The speed profile (sec. VI): analytic cases, the segment formula, boundary speeds, and travel
time against an independent fine-grid integration of the continuous ellipse."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hil.errors import PlanningError
from planner.limits import Limits
from planner.path import SplinePath
from planner.profile import speed_profile


def segment_utilisation(s, kappa, v, limits):
    """The segment formula, written out again: constant a per segment, radial at both ends."""
    u = v**2
    a = (u[1:] - u[:-1]) / (2 * (s[1:] - s[:-1]))
    radial = np.maximum(u[:-1] * np.abs(kappa[:-1]), u[1:] * np.abs(kappa[1:]))
    return (a / limits.a_tang_max) ** 2 + (radial / limits.a_rad_max) ** 2


def reference_profile(s, kappa, limits, v_start, v_end):
    """Independent fine-grid integration of the continuous problem.

    The fastest curve from a speed obeys du/ds = 2 A sqrt(1 - (u kappa / B)^2) (u = v^2); with
    kappa constant over a step of length h it integrates exactly to
    u = (B / kappa) sin(asin(u0 kappa / B) + 2 A kappa h / B). Forward from the start, backward
    from the end (or free), each capped by v_max, the rim speed and the radial limit at the grid
    points; the profile is their minimum. Returns (u, travel time, forward u, backward u).
    """
    A, B = limits.a_tang_max, limits.a_rad_max
    k = np.abs(kappa)
    km = 0.5 * (k[1:] + k[:-1])
    h = np.diff(s)
    with np.errstate(divide="ignore"):
        cap = np.minimum(B / k, limits.v_max**2)
    cap = np.minimum(cap, (limits.v_wheel_max / (1 + k * limits.track_width / 2)) ** 2)

    def step(u, kk, hh):
        if kk < 1e-12:
            return u + 2 * A * hh
        radius = B / kk
        phi = math.asin(min(1.0, u / radius)) + 2 * A * kk * hh / B
        return radius * math.sin(min(math.pi / 2, phi))

    n = s.size
    caps, kms, hs = cap.tolist(), km.tolist(), h.tolist()
    fwd = [0.0] * n
    fwd[0] = min(v_start**2, caps[0])
    for i in range(n - 1):
        fwd[i + 1] = min(caps[i + 1], step(fwd[i], kms[i], hs[i]))
    back = [0.0] * n
    back[-1] = caps[-1] if v_end is None else min(v_end**2, caps[-1])
    for i in range(n - 2, -1, -1):
        back[i] = min(caps[i], step(back[i + 1], kms[i], hs[i]))
    u = np.minimum(fwd, back)
    v = np.sqrt(u)
    return u, float(np.sum(2 * h / (v[1:] + v[:-1]))), np.array(fwd), np.array(back)


def constant_curvature(length, kappa, n):
    s = np.linspace(0.0, length, n)
    return s, np.full(n, kappa)


# -- analytic cases ------------------------------------------------------------------------


@pytest.mark.parametrize(("distance", "a_tang"), [(3.0, 2.0), (0.5, 0.7), (10.0, 3.0)])
def test_straight_line_rest_to_rest_takes_two_root_d_over_a(distance, a_tang):
    s, kappa = constant_curvature(distance, 0.0, 1001)
    prof = speed_profile(s, kappa, Limits(a_tang_max=a_tang))
    assert prof.travel_time == pytest.approx(2 * math.sqrt(distance / a_tang), rel=1e-6)
    assert prof.v.max() == pytest.approx(math.sqrt(a_tang * distance), rel=1e-3)
    assert prof.v[0] == prof.v[-1] == 0.0


def test_straight_line_with_a_top_speed_is_a_trapezoid():
    distance, a_tang, v_max = 3.0, 2.0, 1.0
    s, kappa = constant_curvature(distance, 0.0, 3001)
    prof = speed_profile(s, kappa, Limits(a_tang_max=a_tang, v_max=v_max))
    assert prof.travel_time == pytest.approx(distance / v_max + v_max / a_tang, rel=1e-6)
    assert prof.v.max() == pytest.approx(v_max)


@pytest.mark.parametrize("radius", [0.25, 1.0, 3.0])
def test_circle_is_driven_at_root_a_rad_r(radius):
    a_rad = 4.0
    speed = math.sqrt(a_rad * radius)
    length = 2 * math.pi * radius
    s, kappa = constant_curvature(length, 1 / radius, 2001)
    prof = speed_profile(s, kappa, Limits(a_rad_max=a_rad), start_speed=speed, end_speed=speed)
    assert np.allclose(prof.v, speed, rtol=1e-12)
    assert np.allclose(prof.a_tang, 0.0, atol=1e-9)
    assert prof.travel_time == pytest.approx(length / speed, rel=1e-12)


def test_circle_from_rest_follows_the_closed_form_ellipse_curve():
    """From rest on a circle the fastest curve is u = (B / kappa) sin(2 A kappa s / B) until
    it reaches the radial limit at s = pi B / (4 A kappa), then stays there."""
    a_tang, a_rad, kappa = 2.0, 4.0, 2.0
    s, k = constant_curvature(1.5, kappa, 20001)
    prof = speed_profile(s, k, Limits(a_tang_max=a_tang, a_rad_max=a_rad), end_speed=None)
    top = a_rad / kappa
    exact = top * np.sin(np.minimum(2 * a_tang * kappa * s / a_rad, math.pi / 2))
    assert np.all(prof.v**2 <= exact + 1e-9)  # the segment formula is conservative ...
    assert np.allclose(prof.v**2, exact, atol=3e-3 * top)  # ... and converges to the curve
    # the discrete curve nears the limit asymptotically: segment ends share the ellipse
    assert prof.v[-1] ** 2 == pytest.approx(top, rel=1e-4)


def test_wheel_rim_speed_bounds_a_circle():
    radius, track, v_wheel = 0.5, 0.16, 0.9
    s, kappa = constant_curvature(1.0, 1 / radius, 501)
    limits = Limits(track_width=track, v_wheel_max=v_wheel)
    prof = speed_profile(s, kappa, limits, end_speed=None)
    rim = v_wheel / (1 + track / (2 * radius))
    assert prof.v.max() == pytest.approx(rim, rel=1e-12)
    assert np.all(prof.v * (1 + np.abs(kappa) * track / 2) <= v_wheel * (1 + 1e-12))


def test_free_end_runs_as_fast_as_the_limits_allow():
    s, kappa = constant_curvature(2.0, 0.0, 801)
    prof = speed_profile(s, kappa, Limits(a_tang_max=1.5), start_speed=0.5, end_speed=None)
    assert prof.v[-1] ** 2 == pytest.approx(0.25 + 2 * 1.5 * 2.0, rel=1e-9)


def test_turning_points_are_driven_at_the_radial_limit_with_no_tangential_acceleration():
    path = SplinePath([[0, 0], [1.5, 0.6], [2.0, 2.0], [3.5, 2.2]], 0.0, 0.0)
    smp = path.sample(4001)
    limits = Limits()
    prof = speed_profile(smp.s, smp.kappa, limits)
    turning = prof.turning_points()
    assert turning.size >= 2
    k = np.abs(smp.kappa)
    for j in turning:
        assert k[j] >= k[j - 1] and k[j] > k[j + 1]
        if prof.v[j] ** 2 >= limits.a_rad_max / k[j] * (1 - 1e-9):
            assert prof.v[j] == pytest.approx(math.sqrt(limits.a_rad_max / k[j]), rel=1e-9)
            # a_tang = 0 on both segments at the turning point (to round-off in sqrt(1 - r^2))
            assert prof.a_tang[j - 1] == pytest.approx(0.0, abs=1e-6)
            assert prof.a_tang[j] == pytest.approx(0.0, abs=1e-6)


def test_profile_is_the_minimum_of_its_pieces():
    path = SplinePath([[0, 0], [1.2, 0.8], [2.0, -0.5], [3.0, 0.4]], 0.3, 0.0)
    smp = path.sample(3001)
    prof = speed_profile(smp.s, smp.kappa, Limits(v_max=2.0), start_speed=0.4, end_speed=0.2)
    pieces = prof.pieces()
    curves = [pieces.limit, pieces.start, pieces.end] + [c for _, c in pieces.turning]
    assert len(pieces.turning) >= 1
    assert np.allclose(np.nanmin(np.vstack(curves), axis=0), prof.v, rtol=1e-5, atol=1e-9)
    assert pieces.start[0] == pytest.approx(0.4) and pieces.end[-1] == pytest.approx(0.2)
    for j, curve in pieces.turning:
        assert curve[j] == pytest.approx(pieces.limit[j])


def test_any_grid_spacing_gives_the_same_profile():
    path = SplinePath([[0, 0], [1.0, 1.0], [2.5, 0.5]], 0.0, -0.5)
    limits = Limits(v_max=1.5)
    even, uneven = path.sample(6001), path.sample_uniform_u(3000)
    t_even = speed_profile(even.s, even.kappa, limits).travel_time
    t_uneven = speed_profile(uneven.s, uneven.kappa, limits).travel_time
    assert t_uneven == pytest.approx(t_even, rel=2e-4)


# -- infeasible requests -------------------------------------------------------------------


def test_a_start_speed_above_the_limits_names_the_start_and_the_most_allowed():
    s, kappa = constant_curvature(1.0, 2.0, 201)  # radial limit sqrt(4 / 2) = 1.414 m/s
    with pytest.raises(PlanningError, match=r"start speed 2 m/s .* at most 1\.41421 m/s"):
        speed_profile(s, kappa, Limits(), start_speed=2.0, end_speed=None)


def test_a_start_speed_that_cannot_brake_in_time_is_rejected():
    s, kappa = constant_curvature(0.5, 0.0, 501)  # braking to rest over 0.5 m at 2 m/s^2
    with pytest.raises(PlanningError, match=r"start speed 2 m/s .* at most 1\.41421"):
        speed_profile(s, kappa, Limits(), start_speed=2.0, end_speed=0.0)


def test_a_goal_speed_above_the_limits_names_the_goal():
    s, kappa = constant_curvature(1.0, 0.0, 101)
    with pytest.raises(PlanningError, match=r"goal speed 3 m/s .* at most 2 m/s"):
        speed_profile(s, kappa, Limits(v_max=2.0), end_speed=3.0)


def test_a_goal_speed_out_of_reach_names_the_goal_and_the_reachable_speed():
    s, kappa = constant_curvature(1.0, 0.0, 1001)  # from rest at most sqrt(2 * 2 * 1) = 2 m/s
    with pytest.raises(
        PlanningError, match=r"goal speed 2\.5 m/s cannot be reached .* at most 2 m/s"
    ):
        speed_profile(s, kappa, Limits(), end_speed=2.5)


def test_a_single_segment_from_rest_to_rest_names_the_segment_and_asks_for_more_samples():
    # its one segment starts and ends at rest: no constant acceleration drives it in finite time
    with pytest.raises(
        PlanningError, match=r"stops between s = 0 m and 1 m: .* more than 2 samples"
    ):
        speed_profile(np.array([0.0, 1.0]), np.zeros(2), Limits())
    assert speed_profile(np.array([0.0, 1.0, 2.0]), np.zeros(3), Limits()).travel_time == 2.0


@pytest.mark.parametrize(
    ("s", "kappa", "match"),
    [
        ([0.0], [0.0], "n >= 2"),
        ([0.0, 1.0], [0.0, math.nan], "finite"),
        ([0.0, 0.0, 1.0], [0.0, 0.0, 0.0], "strictly increasing"),
    ],
)
def test_malformed_grids_are_rejected(s, kappa, match):
    with pytest.raises(PlanningError, match=match):
        speed_profile(np.array(s), np.array(kappa), Limits())


# -- properties over random paths ----------------------------------------------------------


@st.composite
def problems(draw):
    """A spline from a random start through 0-3 knots to a goal 0.6-6 m further, with limits and
    boundary speeds."""
    heading = draw(st.floats(-math.pi, math.pi))
    start = np.array([draw(st.floats(-5.0, 5.0)), draw(st.floats(-5.0, 5.0))])
    points, direction = [start], heading + draw(st.floats(-0.8, 0.8))
    for _ in range(draw(st.integers(0, 3)) + 1):
        points.append(
            points[-1]
            + draw(st.floats(0.6, 1.6)) * np.array([math.cos(direction), math.sin(direction)])
        )
        direction += draw(st.floats(-0.9, 0.9))
    points = np.array(points)
    last = points[-1] - points[-2]
    end_heading = math.atan2(last[1], last[0]) + draw(st.floats(-0.8, 0.8))
    limits = Limits(
        a_tang_max=draw(st.floats(0.5, 3.0)),
        a_rad_max=draw(st.floats(1.0, 6.0)),
        v_max=draw(st.sampled_from([math.inf, 0.8, 1.5, 3.0])),
        track_width=draw(st.sampled_from([0.0, 0.16, 0.4])),
        v_wheel_max=draw(st.sampled_from([math.inf, 1.0, 2.0])),
    )
    v_start = draw(st.sampled_from([0.0, 0.3, 1.0]))
    v_end = draw(st.sampled_from([0.0, None, 0.5]))
    return SplinePath(points, heading, end_heading), limits, v_start, v_end


@settings(max_examples=60)
@given(problems())
def test_random_profiles_hold_the_limits_and_the_boundary_speeds_and_are_time_optimal(problem):
    path, limits, v_start, v_end = problem
    smp = path.sample(4001)
    fine = path.sample(4 * 4000 + 1)
    u_ref, t_ref, fwd, back = reference_profile(fine.s, fine.kappa, limits, v_start, v_end)
    try:
        prof = speed_profile(smp.s, smp.kappa, limits, v_start, v_end)
    except PlanningError as exc:
        # only refused when the independent integration (nearly) refuses too
        message = str(exc)
        if message.startswith("start speed"):
            assert back[0] < v_start**2 * (1 + 2e-3)
        elif "cannot be reached" in message:
            assert fwd[-1] < v_end**2 * (1 + 2e-3)
        else:
            assert message.startswith("goal speed")
            assert u_ref[-1] < v_end**2 * (1 + 2e-3)
        return
    use = segment_utilisation(smp.s, smp.kappa, prof.v, limits)
    assert np.all(use <= 1 + 1e-6)
    assert np.all(prof.v <= limits.v_max * (1 + 1e-9))
    rim = prof.v * (1 + np.abs(smp.kappa) * limits.track_width / 2)
    assert np.all(rim <= limits.v_wheel_max * (1 + 1e-9))
    assert prof.v[0] == pytest.approx(v_start, abs=1e-12)
    if v_end is not None:
        assert prof.v[-1] == pytest.approx(v_end, rel=1e-6, abs=1e-12)
    assert prof.travel_time == pytest.approx(t_ref, rel=1e-3)
    assert prof.t[-1] == pytest.approx(np.sum(2 * np.diff(smp.s) / (prof.v[1:] + prof.v[:-1])))
