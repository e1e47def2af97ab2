"""The time-optimal speed profile v(s) on a sampled path under the acceleration ellipse (sec. VI).

Discretisation ("the segment formula"). The path is sampled at s_0 < ... < s_{n-1} with
curvature kappa_i. Between two samples the tangential acceleration is constant, so u = v^2 is
linear in s and segment i has a_i = (u_{i+1} - u_i) / (2 ds_i). Segment i is feasible when the
ellipse (28)-(29) holds at both of its ends with that acceleration::

    (a_i / a_tang_max)^2 + (max(u_i |kappa_i|, u_{i+1} |kappa_{i+1}|) / a_rad_max)^2 <= 1,

which is :func:`ellipse_utilisation` <= 1, and every sample respects its speed cap
(:meth:`Limits.speed_cap`: v_max, the wheel rim speeds, v^2 |kappa| <= a_rad_max).

The paper builds the profile as the minimum of the fastest deceleration/acceleration curves
around every turning point and from the start and end speeds. On the grid that minimum is the
maximal feasible profile, computed here as two envelopes: backward from the end speed under the
caps (the speeds from which the end can still be reached, a_tang <= 0), then forward from the
start speed under those. Each envelope solves w_{i+1} = min(cap_{i+1}, w_i + beta_i(w_i)), where
beta_i(w) is the largest step segment i allows from w. beta_i decreases with w (the tangential
budget a_tang_max sqrt(1 - (v^2 kappa / a_rad_max)^2) shrinks with speed), so freezing the
budgets at a profile that lies above the solution gives a frozen recursion
w_{i+1} = min(cap_{i+1}, w_i + b_i) whose exact solution ``C + minimum.accumulate(cap - C)``
(C = cumsum(b)) is feasible and lies below it; freezing at that one gives a profile above. The
envelope starts from the budgets at rest (a profile above), alternates the two and stops when
their travel times agree to ``rtol`` (which bounds how much slower than the exact solution of
the discrete problem it is); it returns the profile below, which satisfies the segment formula
exactly (to round-off). Each iteration is a dozen whole-array numpy operations.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from hil.errors import PlanningError
from planner.limits import Limits

#: [m/s] Below the sum of two speeds from any positive u (sqrt of the least double is
#: 2.2e-162 m/s), the floor of that sum in the travel time: only a segment that starts and ends
#: at rest meets it, and takes 2 ds / _TINY rather than a division by zero. Such a segment
#: (counted as 0 s before the floor replaced a mask) arises only on grids that end in
#: PlanningError: two adjacent caps of 0, or steps below 1e-162 m.
_TINY = 1e-162


class _Envelope:
    """Maximal solution of w_{i+1} = min(cap_{i+1}, w_i + beta_i(w_i)) along one direction.

    Parameters
    ----------
    ds : ndarray (n - 1,) [m]
        Segment lengths in the direction of travel.
    k_from, k_to : ndarray (n - 1,) [1/m]
        |kappa| at each segment's first and second sample in that direction.
    limits : Limits
    """

    def __init__(self, ds: np.ndarray, k_from: np.ndarray, k_to: np.ndarray, limits: Limits):
        c = 2.0 * limits.a_tang_max * ds  # largest step of u = v^2 at zero radial load
        q_from = k_from / limits.a_rad_max
        q_to = k_to / limits.a_rad_max
        rho2 = (c * q_to) ** 2
        one_rho2 = 1.0 + rho2
        scale2 = (c / one_rho2) ** 2
        # both ends' terms as rows: budget = min over rows of sqrt(level - w^2 drop) (- slope w)
        self._level = np.array((c * c, scale2 * one_rho2))
        self._drop = np.array(((c * q_from) ** 2, scale2 * q_to**2))
        self._slope = rho2 / one_rho2
        self._two_ds = 2.0 * ds
        m = ds.size
        self._terms = np.empty((2, m))
        # reused outputs: the budgets (n - 1,); a scratch (n - 1,) for w^2 and slope w in the
        # budget and for the speed sums in the travel time; the running sum of the budgets (n,),
        # its first element staying 0; the speeds (n,)
        self._budgets = np.empty(m)
        self._scratch = np.empty(m)
        self._cum = np.zeros(m + 1)
        self._speeds = np.empty(m + 1)
        # views made once: numpy takes longer to make a view than to fill 10 elements
        self._rows = (self._terms[0], self._terms[1])
        self._drop_rows = (self._drop[0], self._drop[1])
        self._cum_tail = self._cum[1:]
        self._v_ends = (self._speeds[1:], self._speeds[:-1])
        # np.maximum is three times faster against an array of zeros than against the scalar 0.0
        self._zeros = np.zeros((2, m))
        self._zero_row = self._zeros[0]
        self._tiny = np.full(m, _TINY)

    def budget(self, w: np.ndarray) -> np.ndarray:
        """beta(w) (n - 1,) [m^2/s^2]: the largest u_{i+1} - u_i segment i allows from u_i = w.

        Both ends' ellipse conditions must hold with a = (u_{i+1} - w) / (2 ds):
        the first end gives  c sqrt(1 - (w k_from / B)^2),
        the second the root of ((y - w) / c)^2 + (y k_to / B)^2 = 1, i.e.
        (c sqrt(1 + rho^2 - (w k_to / B)^2) - rho^2 w) / (1 + rho^2) with rho = c k_to / B,
        where c = 2 a_tang_max ds and B = a_rad_max. Returned in a buffer reused by the next call.
        """
        terms, (first, second) = self._terms, self._rows
        out, tmp = self._budgets, self._scratch
        (drop_first, drop_second), ww = self._drop_rows, np.multiply(w, w, out=tmp)
        np.multiply(drop_first, ww, out=first)  # row by row: faster than broadcasting ww
        np.multiply(drop_second, ww, out=second)
        np.subtract(self._level, terms, out=terms)
        np.maximum(terms, self._zeros, out=terms)
        np.sqrt(terms, out=terms)
        np.subtract(second, np.multiply(self._slope, w, out=tmp), out=second)
        np.minimum(first, second, out=out)
        return np.maximum(out, self._zero_row, out=out)

    def frozen(self, w0: float, caps: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Exact solution (a new array) of w_{i+1} = min(caps_{i+1}, w_i + b_i), w_0 = w0."""
        cum = self._cum
        np.add.accumulate(b, out=self._cum_tail)  # cumsum, without its Python wrapper
        w = caps - cum
        w[0] = w0
        np.minimum.accumulate(w, out=w)
        w += cum
        return w

    def travel_time(self, w: np.ndarray) -> float:
        """Travel time [s] of u = w by the constant-acceleration segment formula (30)."""
        np.sqrt(w, out=self._speeds)
        vsum = np.add(*self._v_ends, out=self._scratch)
        np.maximum(vsum, self._tiny, out=vsum)
        np.divide(self._two_ds, vsum, out=vsum)
        return float(np.add.reduce(vsum))

    def solve(
        self, w0: float, caps: np.ndarray, rtol: float, max_iterations: int
    ) -> tuple[np.ndarray, int, float]:
        """The envelope from w0 under caps: (w (n,), frozen solves used, relative time gap)."""
        upper = self.frozen(w0, caps, self.budget(self._zero_row))
        t_upper = self.travel_time(upper)
        iterations = 1
        while True:
            w = self.frozen(w0, caps, self.budget(upper[:-1]))
            t_w = self.travel_time(w)
            iterations += 1
            gap = abs(t_w - t_upper) / t_w if t_w > 0.0 else 0.0
            if gap <= rtol or iterations >= max_iterations:
                break
            upper, t_upper = w, t_w
        if (w > upper).any():  # the last solve was frozen below: freeze above it once more
            upper = np.maximum(upper, w)
            w = self.frozen(w0, caps, self.budget(upper[:-1]))
            iterations += 1
        return w, iterations, gap


class ProfilePieces(NamedTuple):
    """The curves the profile is the minimum of (the paper's Fig. 7), each (n,) [m/s].

    limit : the speed cap at each sample (v_max, rim speeds, radial acceleration).
    start : fastest acceleration from the start speed (under the cap).
    end : fastest deceleration into the end speed, or None when the end speed is free.
    turning : (index, curve) per turning point that limits the speed: the fastest deceleration
        into it and acceleration out of it, NaN where the curve has met the cap again.
    """

    limit: np.ndarray
    start: np.ndarray
    end: np.ndarray | None
    turning: tuple[tuple[int, np.ndarray], ...]


@dataclass(frozen=True, eq=False)
class SpeedProfile:
    """A time-optimal speed profile on a sampled path (SI units).

    Attributes
    ----------
    s, kappa : ndarray (n,) [m], [1/m]
        The grid and its curvature.
    v : ndarray (n,) [m/s]
        Speed (non-negative: the direction of travel is the path's).
    t : ndarray (n,) [s]
        Time at each sample by the segment formula, t[0] = 0.
    a_tang : ndarray (n,) [m/s^2]
        Tangential acceleration of the segment starting at each sample (the last sample repeats
        the last segment's).
    limits : Limits
    start_speed : float [m/s]
    end_speed : float or None [m/s]
        The required end speed; None when it was left free.
    iterations : int
        Frozen-budget solves used by both envelopes.
    gap : float
        Largest relative travel-time difference between an envelope's last two iterates.
    """

    s: np.ndarray
    kappa: np.ndarray
    v: np.ndarray
    t: np.ndarray
    a_tang: np.ndarray
    limits: Limits
    start_speed: float
    end_speed: float | None
    iterations: int
    gap: float

    @property
    def travel_time(self) -> float:
        """t_crit of (30) [s]."""
        return float(self.t[-1])

    @property
    def a_rad(self) -> np.ndarray:
        """Radial acceleration v^2 kappa (28), ndarray (n,) [m/s^2], signed like kappa."""
        return self.v**2 * self.kappa

    def utilisation(self) -> np.ndarray:
        """The segment formula, ndarray (n - 1,): see :func:`ellipse_utilisation`."""
        return ellipse_utilisation(self.s, self.kappa, self.v, self.limits)

    def turning_points(self) -> np.ndarray:
        """Indices of the local maxima of |kappa| (the paper's turning points), ndarray (k,)."""
        k = np.abs(self.kappa)
        return np.nonzero((k[1:-1] >= k[:-2]) & (k[1:-1] > k[2:]))[0] + 1

    def pieces(self) -> ProfilePieces:
        """The curves whose minimum the profile is, for plotting (not used by the planner)."""
        caps = self.limits.speed_cap(self.kappa)
        k = np.abs(self.kappa)
        ds = np.diff(self.s)
        rtol, most = 1e-9, 1000

        def forward(j: int, w0: float) -> np.ndarray:
            env = _Envelope(ds[j:], k[j:-1], k[j + 1 :], self.limits)
            return env.solve(w0, caps[j:], rtol, most)[0]

        def backward(j: int, w0: float) -> np.ndarray:
            env = _Envelope(ds[:j][::-1], k[1 : j + 1][::-1], k[:j][::-1], self.limits)
            return env.solve(w0, caps[: j + 1][::-1], rtol, most)[0][::-1]

        start = forward(0, self.start_speed**2)
        end = None if self.end_speed is None else backward(k.size - 1, self.end_speed**2)
        turning = []
        for j in self.turning_points():
            if not caps[j] < self.limits.v_max**2:
                continue
            curve = np.full(k.size, np.nan)
            curve[j:] = _until_capped(forward(int(j), caps[j]), caps[j:])
            into = _until_capped(backward(int(j), caps[j])[::-1], caps[j::-1])
            curve[: j + 1] = into[::-1]
            turning.append((int(j), np.sqrt(curve)))
        return ProfilePieces(
            limit=np.sqrt(caps),
            start=np.sqrt(start),
            end=None if end is None else np.sqrt(end),
            turning=tuple(turning),
        )


def _until_capped(w: np.ndarray, caps: np.ndarray) -> np.ndarray:
    """w with NaN after the first sample where it meets the cap again after leaving it."""
    below = np.nonzero(w < caps)[0]
    if below.size:
        again = np.nonzero(w[below[0] :] >= caps[below[0] :])[0]
        if again.size:
            w = w.copy()
            w[below[0] + again[0] + 1 :] = np.nan
    return w


def ellipse_utilisation(
    s: np.ndarray, kappa: np.ndarray, v: np.ndarray, limits: Limits
) -> np.ndarray:
    """Ellipse utilisation of each segment by the segment formula, ndarray (n - 1,).

    For segment i (samples i and i+1), a_i = (v_{i+1}^2 - v_i^2) / (2 (s_{i+1} - s_i)) and
    ``(a_i / a_tang_max)^2 + (max(v_i^2 |kappa_i|, v_{i+1}^2 |kappa_{i+1}|) / a_rad_max)^2``:
    the ellipse (28)-(29) evaluated at both ends of the segment with its constant tangential
    acceleration. A profile respects the ellipse when every value is <= 1.
    """
    u = np.asarray(v, dtype=float) ** 2
    a = np.diff(u) / (2.0 * np.diff(s))
    radial = np.maximum(u[:-1] * np.abs(kappa[:-1]), u[1:] * np.abs(kappa[1:]))
    return (a / limits.a_tang_max) ** 2 + (radial / limits.a_rad_max) ** 2


def _checked_grid(
    s: np.ndarray, kappa: np.ndarray, start_speed: float, end_speed: float | None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``s`` and ``kappa`` as float arrays and the steps of ``s``, or PlanningError."""
    s = np.asarray(s, dtype=float)
    kappa = np.asarray(kappa, dtype=float)
    if s.ndim != 1 or s.size < 2 or kappa.shape != s.shape:
        raise PlanningError(
            f"a speed profile needs s and kappa of equal shape (n,), n >= 2, "
            f"got {s.shape} and {kappa.shape}"
        )
    if not (np.isfinite(s).all() and np.isfinite(kappa).all()):
        raise PlanningError("s [m] and kappa [1/m] must be finite")
    ds = s[1:] - s[:-1]  # np.diff's arithmetic, without its Python wrapper
    if (ds <= 0.0).any():
        raise PlanningError(f"s must be strictly increasing [m], got a step of {ds.min():.3g} m")
    for name, value in (("start speed", start_speed), ("end speed", end_speed)):
        if value is not None and not (math.isfinite(value) and value >= 0.0):
            raise PlanningError(f"{name} must be a finite number >= 0 m/s, got {value}")
    return s, kappa, ds


def speed_profile(
    s: np.ndarray,
    kappa: np.ndarray,
    limits: Limits,
    start_speed: float = 0.0,
    end_speed: float | None = 0.0,
    rtol: float = 1e-6,
    max_iterations: int = 200,
) -> SpeedProfile:
    """The fastest speed profile along a sampled path within ``limits`` (paper sec. VI).

    Parameters
    ----------
    s : ndarray (n,) [m]
        Strictly increasing arc length, n >= 2 (any spacing).
    kappa : ndarray (n,) [1/m]
        Curvature at the samples (eq. 4).
    limits : Limits
    start_speed : float [m/s]
        Speed at s[0], >= 0.
    end_speed : float or None [m/s]
        Speed required at s[-1], >= 0; None leaves it free (as fast as the limits allow).
    rtol : float
        Each envelope stops when its last two iterates' travel times agree to this.
    max_iterations : int
        Cap on the frozen-budget solves per envelope (the result stays feasible if reached).

    Raises
    ------
    PlanningError
        When the start or end speed is more than the limits allow (the message names the end,
        the speed asked for and the most allowed), or the grid is malformed.
    """
    s, kappa, ds = _checked_grid(s, kappa, start_speed, end_speed)
    limit = limits.speed_cap(kappa)
    if end_speed is not None and end_speed**2 > limit[-1] * (1.0 + 1e-12):
        raise PlanningError(
            f"goal speed {end_speed:.6g} m/s is more than the limits allow at the goal: "
            f"at most {math.sqrt(limit[-1]):.6g} m/s"
        )
    # No feasible profile outruns pure acceleration from the start, so that bound joins the
    # caps after the first sample (it keeps every cap finite and changes nothing else).
    caps = np.minimum(limit, start_speed**2 + 2.0 * limits.a_tang_max * (s - s[0]))
    caps[0] = limit[0]
    w_end = caps[-1] if end_speed is None else min(end_speed**2, caps[-1])
    k = np.abs(kappa)
    # the backward pass on contiguous copies: numpy runs faster on them than on reversed views
    back = _Envelope(ds[::-1].copy(), k[:0:-1].copy(), k[-2::-1].copy(), limits)
    hi, it_back, gap_back = back.solve(w_end, caps[::-1].copy(), rtol, max_iterations)
    hi = hi[::-1]
    if start_speed**2 > hi[0] * (1.0 + 1e-12):
        raise PlanningError(
            f"start speed {start_speed:.6g} m/s is more than the limits allow at the start: "
            f"at most {math.sqrt(hi[0]):.6g} m/s"
        )
    fwd = _Envelope(ds, k[:-1], k[1:], limits)
    u, it_fwd, gap_fwd = fwd.solve(min(start_speed**2, hi[0]), hi, rtol, max_iterations)
    if end_speed is not None and u[-1] < end_speed**2 * (1.0 - 1e-6):
        raise PlanningError(
            f"goal speed {end_speed:.6g} m/s cannot be reached from the start speed "
            f"{start_speed:.6g} m/s within the acceleration limits on this {s[-1] - s[0]:.6g} m "
            f"path: at most {math.sqrt(u[-1]):.6g} m/s"
        )
    v = np.sqrt(u)
    vsum = v[1:] + v[:-1]
    if (vsum <= 0.0).any():
        i = int(np.argmin(vsum))
        raise PlanningError(
            f"the speed profile stops between s = {s[i]:.6g} m and {s[i + 1]:.6g} m: "
            f"the path needs more than {s.size} samples to start and stop on"
        )
    two_ds = 2.0 * ds
    t = np.zeros(s.size)
    np.add.accumulate(two_ds / vsum, out=t[1:])  # exact for constant acceleration on a segment
    a_tang = np.empty(s.size)
    np.divide(u[1:] - u[:-1], two_ds, out=a_tang[:-1])
    a_tang[-1] = a_tang[-2]
    return SpeedProfile(
        s=s,
        kappa=kappa,
        v=v,
        t=t,
        a_tang=a_tang,
        limits=limits,
        start_speed=float(start_speed),
        end_speed=None if end_speed is None else float(end_speed),
        iterations=it_back + it_fwd,
        gap=max(gap_back, gap_fwd),
    )
