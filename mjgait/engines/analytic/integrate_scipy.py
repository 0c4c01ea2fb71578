"""The compiled integrator's reference driver: one phase on SciPy's ``solve_ivp`` (DOP853).

:func:`integrate_phase_scipy` takes the arguments of
:func:`mjgait.engines.analytic.integrate.integrate_phase` and returns the same, running the
same compiled right-hand side and event functions in SciPy's Python stepping loop
(``StepOptions(integrator="scipy")``): an independent check of the compiled integrator and
the benchmark's baseline of a straightforward SciPy driver.
"""

from __future__ import annotations

import numpy as np

from mjgait.engines.analytic.integrate import EV_DIRECTION, N_EV, _record, event_values, lower, phase_rhs

__all__ = ["integrate_phase_scipy"]


def integrate_phase_scipy(y0, t0, t_end, h0, model, mode, limits, active, rec, n_rec):
    """:func:`integrate_phase` on SciPy's ``solve_ivp`` (DOP853, Python stepping loop).

    Same arguments and return value. It runs the same compiled right-hand side and
    event functions, so it serves as an independent check of the compiled
    integrator and as the benchmark's baseline of a straightforward SciPy driver.
    """
    from scipy.integrate import solve_ivp

    contact, sw_locked, K0 = mode
    rtol, atol, h_max, y_fall, y_floor, rec_dt = limits
    rec_t, rec_y, g_min = rec
    model.clock[1] = t0

    def fun(t, y):
        return phase_rhs(y, model, contact, sw_locked, K0)[0]

    evs, idx = [], []
    for e in range(N_EV):
        if active[e]:
            def ev(t, y, e=e):
                return event_values(y, model, contact, sw_locked, K0, y_fall, y_floor)[e]
            ev.terminal = True
            ev.direction = float(EV_DIRECTION[e])
            evs.append(ev)
            idx.append(e)
    sol = solve_ivp(fun, (t0, t_end), y0, method="DOP853", rtol=rtol, atol=atol, events=evs,
                    first_step=min(h0, t_end - t0), max_step=h_max, dense_output=rec_dt > 0.0)
    if sol.status < 0:
        return t0, y0, -1, h0, n_rec, False
    for yy in sol.y.T[:-1] if sol.status == 1 else sol.y.T:  # the accepted steps, the event state excluded
        lower(g_min, event_values(yy, model, contact, sw_locked, K0, y_fall, y_floor))
    if sol.status == 1:
        times = [(te[0], e, ye[0]) for te, e, ye in zip(sol.t_events, idx, sol.y_events, strict=True) if len(te)]
        end = min(times, key=lambda x: x[0])
    else:
        end = (sol.t[-1], -1, sol.y[:, -1])
    if rec_dt > 0.0:  # the start, the grid times inside the phase (dense output), the end
        n_rec = _record(rec_t, rec_y, n_rec, t0, y0)
        grid = np.arange(np.floor(t0 / rec_dt) + 1.0, np.ceil(end[0] / rec_dt) + 1.0) * rec_dt
        for tt in grid[(grid > t0) & (grid < end[0])]:
            n_rec = _record(rec_t, rec_y, n_rec, tt, sol.sol(tt))
    else:
        for tt, yy in zip(sol.t, sol.y.T, strict=True):
            n_rec = _record(rec_t, rec_y, n_rec, tt, yy)
    if sol.status == 1:
        t_ev, e, y_ev = end
        n_rec = _record(rec_t, rec_y, n_rec, t_ev, y_ev)
        return t_ev, y_ev, e, h0, n_rec, True
    return sol.t[-1], sol.y[:, -1], -1, h0, n_rec, True
