"""Our speed profile against toppra (TOPP-RA) on the same path, grid and limits, in one run.

toppra gets our path's samples as its geometric path (``SplineInterpolator`` on (s, x, y)) and
the same grid. The ellipse enters through its ``LinearConstraint`` machinery as ``--facets``
tangent facets in (a_tang, a_rad) = (|q'| sdd + q'.q''/|q'| sd^2, |q'|^2 kappa sd^2) (the
circumscribed polygon, so toppra gets slightly more than the ellipse); v_max and the rim speed
enter as bounds on sd^2. Both the interpolation discretisation (constraints at both ends of a
stage, like our segment formula) and collocation (at its start only) are run. Travel times are
the constant-acceleration segment formula on the grid for both.

Prints per path and grid size: travel times and their relative difference, compute times (our
``speed_profile``, median of all its runs, :data:`OURS_RUNS` before each of toppra's, so that
both are timed under the same load; toppra's constraint setup + ``compute_parameterization``,
median of ``--repeats``) and the speed-up.
Targets: our travel time <= toppra's + 0.1 %, our compute >= 50x faster.

Run: ``python benchmarks/bench_planner_toppra.py [--samples N ...] [--facets K] [--repeats R]``
(needs the ``bench`` extra: ``pip install -e ".[bench]"``).
"""

from __future__ import annotations

import argparse
import logging
import statistics
import time

import numpy as np
import toppra
from toppra.constraint import DiscretizationType, LinearConstraint
from toppra.constraint.linear_constraint import canlinear_colloc_to_interpolate

from planner import Limits, SplinePath, default_problem, plan, speed_profile


class EllipseConstraint(LinearConstraint):
    """The acceleration ellipse as ``facets`` tangent half-planes, plus speed caps on sd^2."""

    def __init__(self, limits: Limits, facets: int, interpolate: bool) -> None:
        super().__init__()
        angle = 2 * np.pi * np.arange(facets) / facets
        # tangent to (a/A)^2 + (r/B)^2 = 1 at (A cos, B sin): a cos / A + r sin / B <= 1
        self.facets = np.column_stack(
            (np.cos(angle) / limits.a_tang_max, np.sin(angle) / limits.a_rad_max)
        )
        self.limits = limits
        self.interpolate = interpolate
        self.discretization_type = (
            DiscretizationType.Interpolation if interpolate else DiscretizationType.Collocation
        )

    def compute_constraint_params(self, path, gridpoints):
        d1, d2 = path(gridpoints, 1), path(gridpoints, 2)
        speed = np.hypot(d1[:, 0], d1[:, 1])
        kappa = (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / speed**3
        n = gridpoints.size
        a = np.column_stack((speed, np.zeros(n)))
        b = np.column_stack(((d1 * d2).sum(axis=1) / speed, speed**2 * kappa))
        c = np.zeros((n, 2))
        F = np.repeat(self.facets[None], n, axis=0)
        g = np.ones((n, self.facets.shape[0]))
        lim = self.limits
        cap = np.minimum(
            lim.v_max**2, (lim.v_wheel_max / (1 + np.abs(kappa) * lim.track_width / 2)) ** 2
        )
        xbound = np.column_stack((np.zeros(n), np.minimum(cap, 1e12) / speed**2))
        if self.interpolate:
            a, b, c, F, g = canlinear_colloc_to_interpolate(a, b, c, F, g, None, None, gridpoints)[
                :5
            ]
        return a, b, c, F, g, None, xbound


#: Runs of our profile before each of toppra's: under 5 ms each, so a median of many is cheap,
#: and spread among toppra's runs it is timed under the same load as they are.
OURS_RUNS = 25


def ours_times(smp, limits, runs):
    """Compute times [s] of ``runs`` runs of our speed profile on the sample ``smp``."""
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        speed_profile(smp.s, smp.kappa, limits)
        times.append(time.perf_counter() - t0)
    return times


def toppra_profile(s, x, y, limits, facets, interpolate):
    """(travel time [s], compute time [s]) of toppra on the grid s."""
    path = toppra.SplineInterpolator(s, np.column_stack((x, y)))
    t0 = time.perf_counter()
    instance = toppra.algorithm.TOPPRA(
        [EllipseConstraint(limits, facets, interpolate)],
        path,
        gridpoints=s,
        solver_wrapper="seidel",
    )
    _, sd, _ = instance.compute_parameterization(0.0, 0.0)
    elapsed = time.perf_counter() - t0
    return float(np.sum(2 * np.diff(s) / (sd[1:] + sd[:-1]))), elapsed


def cases():
    problem = default_problem()
    yield "default problem", plan(problem).path, problem.limits
    yield (
        "S-bend, paper ellipse",
        SplinePath([[0, 0], [1.5, 0.6], [2.0, 2.0], [3.5, 2.2]], 0.0, 0.0),
        Limits(),
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, nargs="+", default=[1000, 10_000])
    parser.add_argument("--facets", type=int, default=64)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    if args.facets < 32:
        parser.error("--facets must be >= 32")
    logging.getLogger("toppra").setLevel(logging.ERROR)
    print(f"toppra {args.facets} tangent facets, seidel solver; medians of {args.repeats} runs "
          f"(ours: {OURS_RUNS} before each of them)")  # fmt: skip
    for name, path, limits in cases():
        for n in args.samples:
            smp = path.sample(n)
            prof = speed_profile(smp.s, smp.kappa, limits)
            for interpolate in (True, False):
                ours, runs = [], []
                for _ in range(args.repeats):
                    ours += ours_times(smp, limits, OURS_RUNS)
                    runs.append(
                        toppra_profile(smp.s, smp.x, smp.y, limits, args.facets, interpolate)
                    )
                t_ours = statistics.median(ours)
                travel = runs[0][0]
                t_toppra = statistics.median(r[1] for r in runs)
                rel = prof.travel_time / travel - 1
                scheme = "interpolation" if interpolate else "collocation"
                fast = "ok" if t_toppra >= 50 * t_ours else "BELOW 50x"
                slower = "ok" if rel <= 1e-3 else "SLOWER"
                print(
                    f"  {name:22s} n={n:<6d} toppra {scheme:13s} T {travel:.6f} s, "
                    f"ours {prof.travel_time:.6f} s ({rel:+.2e} {slower})"
                    f"  compute {1e3 * t_toppra:8.1f} ms vs {1e3 * t_ours:5.2f} ms: "
                    f"{t_toppra / t_ours:6.0f}x {fast}"
                )


if __name__ == "__main__":
    main()
