"""An independent statement of a reefed opening through its stages, for scipy's ``solve_ivp``.

Eqs. 7-10 of the paper (``tests.reference_model.derivatives``) while the canopy moves;
the canopy held at a stage's reefed radius r_r (r_c = r_r, dr_c/dt* = 0) while the line
holds it, its radial equation replaced by the constraint whose force is the reefing
line's load; released at the stage's disreef time with dr_c/dt* = 0 from r_r; the last
stage opening to r_c = 1, then the continued mode's held phase at r_c = 1. Written from
the paper's Eqs. 2, 3, 9 and 10, not from the package (``pipeline.physics.reefing`` or
the kernel), so that they can be tested against it.

Conventions (those of ``docs/reefing.md``):
- ``stages``: (r_r, t_disreef*) of each reefed stage in order, r_r = R_r / R_p
  increasing, t_disreef* = t V0 / R_p measured from t* = 0 (the start of the model's
  opening), non-decreasing. A stage whose disreef time is not after the time it would
  start is skipped: the canopy goes straight on to the next stage's radius.
- a first stage with r_r <= r0 starts held at r_r (the reefed bag-strip radius).
- the canopy reaching a stage's radius with dr_c/dt* > 0 is stopped there (an inelastic
  line): the state is projected to dr_c/dt* = 0, x_f, dx_f/dt* and gamma kept, as the
  continued mode does at r_c = 1; the radial velocity lost is recorded (``catch_w``).
- the held phase at full inflation lasts ``post_inflation`` times the full-open stage's
  own inflation time (from its start, the last disreef, to r_c = 1).
- a held stage ends early where the line goes slack (its radial force reaches 0: the
  canopy moves again under Eq. 9, below the same radius) or the lines do (f_x = 0: the
  case ends).
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import minimize_scalar

from tests.reference_model import case_and_start, derivatives, line_force

# A bound on the phases of one history (a line slackening and catching again over and over).
MAX_SEGMENTS = 200


def hold_accelerations(y, c, r_h):
    """(d2x_f/dt*2, f_x, dgamma/dt*, f_r) with the canopy held at r_c = r_h, dr_c/dt* = 0.

    With r_c fixed, Eq. 6 moves the canopy with the forebody (d2x_c/dt*2 = d2x_f/dt*2,
    dx_c/dt* = dx_f/dt* = u), and every dr_c/dt* term of Eqs. 3 and 9 vanishes. With
    m_c = k_c r_h^2, m_a = B_x r_h^3, g = sin(gamma)/Fr^2 and A = d2x_f/dt*2:
      Eq. 2:  (k_t - m_c) A = (k_t - m_c) g - 3/8 f_x
      Eq. 3:  (m_c + m_a) A = m_c g + 3/8 f_x - 3/8 C_D r_h^2 u^2
    solved by numpy for (A, f_x); k_t = inf: A = g. Eq. 9 with d2r_c/dt*2 = 0 leaves the
    line's radial force (over q0 S_p, i.e. 8/3 of Eq. 9's units):
      f_r = 2 C_R r_h^2 u^2 sin(theta) - f_x tan(theta).
    """
    _, uf, _, _, gam = y
    kt, kc, cd, cr, bx, fr, x0 = (c[k] for k in ("k_t", "k_c", "c_d", "c_r", "b_x", "froude", "x0"))
    m_c, m_a = kc * r_h**2, bx * r_h**3
    g = 0.0 if math.isinf(fr) else math.sin(gam) / fr**2
    if math.isinf(kt):
        acc_f = g
        fx = ((m_c + m_a) * acc_f - m_c * g + 0.375 * cd * r_h**2 * uf**2) / 0.375
        gdot = 0.0 if math.isinf(fr) else math.cos(gam) / (fr**2 * uf)
    else:
        mat = np.array([[kt - m_c, 0.375], [m_c + m_a, -0.375]])
        rhs = np.array([(kt - m_c) * g, m_c * g - 0.375 * cd * r_h**2 * uf**2])
        acc_f, fx = np.linalg.solve(mat, rhs)
        gdot = 0.0 if math.isinf(fr) else kt * math.cos(gam) / (fr**2 * (kt + m_a) * uf)
    ray = x0 - math.pi * r_h / 2.0
    theta = math.asin(r_h / ray)
    f_r = 2.0 * cr * r_h**2 * uf**2 * math.sin(theta) - fx * math.tan(theta)
    return acc_f, fx, gdot, f_r


def _hold_derivatives(_t, y, c, r_h):
    acc_f, _, gdot, _ = hold_accelerations(y, c, r_h)
    return [y[1], acc_f, 0.0, 0.0, gdot]


def _event(fun, direction):
    fun.terminal = True
    fun.direction = direction
    return fun


def _peak(fun, t0, t1):
    """(t, value) of the largest fun on [t0, t1]: a fine scan, then a bounded maximisation."""
    if t1 <= t0:
        return t0, fun(t0)
    grid = np.linspace(t0, t1, 801)
    values = np.array([fun(t) for t in grid])
    i = int(np.argmax(values))
    best_t, best = grid[i], values[i]
    if 0 < i < len(grid) - 1:
        opt = minimize_scalar(lambda t: -fun(t), bounds=(grid[i - 1], grid[i + 1]), method="bounded",
                              options={"xatol": 1e-12 * max(1.0, t1)})
        if -opt.fun > best:
            best_t, best = opt.x, -opt.fun
    return best_t, best


class Segment:
    """One phase of the history: ``kind`` free (Eqs. 7-10), hold (at ``radius``) or full
    (held at r_c = 1), during ``stage`` (index into the caps; the last is the full opening)."""

    def __init__(self, kind, stage, radius, sol, t0, t1, c):
        self.kind, self.stage, self.radius, self.sol, self.t0, self.t1, self.c = (
            kind, stage, radius, sol, t0, t1, c)

    def state(self, t):
        return self.sol(t)

    def force(self, t):
        y = self.sol(t)
        if self.kind == "free":
            return line_force(y, self.c)
        return hold_accelerations(y, self.c, self.radius)[1]

    def line_load(self, t):
        """f_r of the held stage at t (0 where the segment is not a reefed hold)."""
        if self.kind != "hold":
            return 0.0
        return hold_accelerations(self.sol(t), self.c, self.radius)[3]


def solve_staged_reference(case: dict, stages: list[tuple[float, float]], post_inflation: float = 1.0,
                           rtol: float = 1e-12, atol: float = 1e-14, t_max: float = 1e4,
                           stall: float = 1e-3, peaks: bool = True) -> dict:
    """A reefed opening through its stages by ``solve_ivp`` (DOP853).

    Parameters
    ----------
    case : the model's inputs as ``tests.reference_model.case_and_start`` takes them.
    stages : (r_r, t_disreef*) of each reefed stage (module docstring).
    post_inflation : the held phase at r_c = 1 over the full-open stage's inflation time.
    peaks : search each stage's largest f_x and line load (NaN without).

    Returns
    -------
    dict: ``segments`` (:class:`Segment`, in time order), ``status`` (end reached,
    collapsed, stalled, slack lines, not inflated by t_max), ``t_full`` (t* of r_c = 1,
    NaN if never), ``t_end``, and ``stages``: per stage (the reefed ones, then the full
    opening) ``status`` (reached, skipped, not reached), ``t_start``, ``t_reached``,
    ``t_release``, ``catch_w``, ``velocity_at_release``, ``fx_peak``, ``t_fx_peak``,
    ``line_peak`` (largest f_r while held), ``t_line_peak`` and ``slack`` (how many times
    the line went slack, when it did).
    """
    c, y0 = case_and_start(case)
    caps = [float(r) for r, _ in stages] + [1.0]
    releases = [float(t) for _, t in stages] + [math.inf]
    if any(b <= a for a, b in itertools.pairwise(caps[:-1])) or any(r > 1.0 for r in caps):
        raise ValueError("stages: reefed radii must increase and be at most 1")
    info = [{"status": "not reached", "t_start": math.nan, "t_reached": math.nan,
             "t_release": math.nan, "catch_w": math.nan, "velocity_at_release": math.nan}
            for _ in caps]
    segments: list[Segment] = []
    t, y = 0.0, np.array(y0, dtype=float)

    def enter(i, t_now):
        """The first stage from i on that is not released by t_now (the others skipped)."""
        while i < len(caps) - 1 and releases[i] <= t_now:
            info[i].update(status="skipped", t_start=t_now, t_release=t_now)
            i += 1
        info[i]["t_start"] = t_now
        return i

    i = enter(0, 0.0)
    kind = "free"
    if caps[i] < 1.0 and caps[i] <= c["r0"]:
        y[2], y[3], kind = caps[i], 0.0, "hold"
        info[i].update(status="reached", t_reached=0.0, catch_w=0.0)
    status, t_full = None, math.nan
    while status is None:
        if len(segments) > MAX_SEGMENTS:
            status = "too many phases"
            break
        cap, release = caps[i], releases[i]
        if kind == "free":
            events = [_event(lambda _t, s, *_, cap=cap: s[2] - cap, 1),
                      _event(lambda _t, s, *_: s[2] - 0.5 * c["r0"], -1),
                      _event(lambda _t, s, *_, release=release: _t - release, 1)]
            sol = solve_ivp(derivatives, (t, t_max), y, method="DOP853", rtol=rtol, atol=atol,
                            events=events, dense_output=True, args=(c,))
            which = [k for k in range(3) if len(sol.t_events[k])]
            t_new = sol.t[-1]
            segments.append(Segment("free", i, None, sol.sol, t, t_new, c))
            t, y = t_new, np.array(sol.y[:, -1], dtype=float)
            if not which:
                status = "not inflated by t_max"
            elif which[0] == 0:
                info[i].update(status="reached", t_reached=t, catch_w=y[3])
                y[2], y[3] = cap, 0.0
                kind = "full" if cap >= 1.0 else "hold"
            elif which[0] == 1:
                status = "collapsed"
            else:
                info[i].update(t_release=t, velocity_at_release=y[1])
                i = enter(i + 1, t)
        elif kind == "hold" and hold_accelerations(y, c, cap)[3] <= 0.0:
            info[i]["slack"] = info[i].get("slack", 0) + 1
            kind = "free"  # the line cannot push: slack from the start of the hold
        elif kind == "hold":
            events = [_event(lambda _t, s, *_, release=release: _t - release, 1),
                      _event(lambda _t, s, *_, cap=cap: hold_accelerations(s, c, cap)[3], -1),
                      _event(lambda _t, s, *_, cap=cap: hold_accelerations(s, c, cap)[1], -1),
                      _event(lambda _t, s, *_: s[1] - stall, -1)]
            sol = solve_ivp(_hold_derivatives, (t, t_max), y, method="DOP853", rtol=rtol, atol=atol,
                            events=events, dense_output=True, args=(c, cap))
            which = [k for k in range(4) if len(sol.t_events[k])]
            t_new = sol.t[-1]
            segments.append(Segment("hold", i, cap, sol.sol, t, t_new, c))
            t, y = t_new, np.array(sol.y[:, -1], dtype=float)
            y[2], y[3] = cap, 0.0
            if not which:
                status = "not inflated by t_max"
            elif which[0] == 0:
                info[i].update(t_release=t, velocity_at_release=y[1])
                i = enter(i + 1, t)
                kind = "free"
            elif which[0] == 1:
                info[i]["slack"] = info[i].get("slack", 0) + 1
                kind = "free"  # the line is slack: Eq. 9 moves the canopy again, below r_r
            else:
                status = "slack lines" if which[0] == 2 else "stalled"
        else:
            t_full = t
            t_stop = min(t_max, t + post_inflation * (t - info[i]["t_start"]))
            events = [_event(lambda _t, s, *_: s[1] - stall, -1),
                      _event(lambda _t, s, *_: hold_accelerations(s, c, 1.0)[1], -1)]
            sol = solve_ivp(_hold_derivatives, (t, t_stop), y, method="DOP853", rtol=rtol, atol=atol,
                            events=events, dense_output=True, args=(c, 1.0))
            segments.append(Segment("full", i, 1.0, sol.sol, t, sol.t[-1], c))
            t, y = sol.t[-1], np.array(sol.y[:, -1], dtype=float)
            status = ("stalled" if len(sol.t_events[0]) else "slack lines" if len(sol.t_events[1])
                      else "end reached")
    for k, entry in enumerate(info):
        mine = [s for s in segments if s.stage == k and s.t1 > s.t0 and peaks]
        found = [_peak(s.force, s.t0, s.t1) for s in mine]
        best = max(found, key=lambda p: p[1]) if found else (math.nan, math.nan)
        lines = [_peak(s.line_load, s.t0, s.t1) for s in mine if s.kind == "hold"]
        line = max(lines, key=lambda p: p[1]) if lines else (math.nan, math.nan)
        entry.update(t_fx_peak=best[0], fx_peak=best[1], t_line_peak=line[0], line_peak=line[1])
    return {"segments": segments, "status": status, "t_full": t_full, "t_end": t, "y_end": y,
            "stages": info, "c": c}


def at(result: dict, t: float) -> tuple[np.ndarray, float, str]:
    """(state, f_x, kind) of a staged solution at t* (the later segment at a boundary)."""
    for seg in reversed(result["segments"]):
        if seg.t0 <= t <= seg.t1:
            return seg.state(t), seg.force(t), seg.kind
    raise ValueError(f"t* {t} outside the solution [0, {result['t_end']}]")
