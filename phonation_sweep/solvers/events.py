"""The integrators' events: closure, opening, impact and release, detected from the gap and applied.

Both ``simulate.integrate`` (fixed RK4 steps) and ``adaptive.integrate_adaptive`` (Dormand-Prince
with error control) freeze the phase (open or closed glottis) within a step, detect an event from
the gap at the step's start and at a trial point (:func:`events`), locate it to ``event_tol`` and
apply it at the located time (:func:`apply_events`).
"""
from __future__ import annotations

from ..physics.kernel import kernel
from ..physics.geometry import basis_integral, throat
from .rk4_step import _rk4
from .stiff_step import copy_into, w_step

EV_IMPACT, EV_RELEASE, EV_CLOSE, EV_OPEN = 1, 2, 3, 4


@kernel
def events(g_old, g_new, gc, phase):
    """Bit mask of the events between two gap values for the current phase."""
    e = 0
    if phase == 1 and g_new <= gc:
        e |= 1 << EV_CLOSE
    if phase == 0 and g_new > gc:
        e |= 1 << EV_OPEN
    if g_old >= 0.0 and g_new < 0.0:
        e |= 1 << EV_IMPACT
    if g_old < 0.0 and g_new >= 0.0:
        e |= 1 << EV_RELEASE
    return e


@kernel(lazy="Tuple((float64, int64, int64))")
def locate_event(stiff, y, t, h, U0a, U0rate, QF, ps2, ps1, phase, m, res, Hbuf, pbuf, k1, k2, k3, k4, p1, f0, J, p0,
                 W, piv, K, fi, tmp, ytry, dwtry, ynew, dw, g_old, gc, c, event_tol, ev):
    """Bisect a step of size h from (t, y) that ends with the events ``ev``: a Rosenbrock-W step
    (``stiff``; f0, J, p0 and the work arrays of ``stiff_step``) or an RK4 step (its first stage
    k1, p1 at (t, y) given) is retaken to the midpoint until the event is bracketed to
    ``event_tol``.  ``ynew`` and ``dw`` receive the state and work/loss at the crossed end.
    Returns (step to the crossed end [s], its event mask, number of retaken steps)."""
    lo = 0.0
    hi = h
    n = 0
    while hi - lo > event_tol:
        mid = 0.5 * (lo + hi)
        if stiff:
            w_step(y, t, mid, U0a, U0rate, QF, ps2, ps1, phase, m, res, Hbuf, pbuf, f0, J, p0, W, piv, K, tmp,
                   fi, ytry, dwtry)
        else:
            # the first stage at (t, y) is the step's: k1 and p1 are unchanged
            _rk4(y, t, mid, U0a, U0rate, QF, ps2, ps1, phase, m, res, Hbuf, pbuf, k1, k2, k3, k4, tmp,
                 ytry, dwtry, p1, True)
        n += 1
        e = events(g_old, throat(ytry[0], ytry[1], c)[0], gc, phase)
        if e != 0:
            hi = mid
            copy_into(ynew, ytry)
            copy_into(dw, dwtry)
            ev = e
        else:
            lo = mid
    return hi, ev, n


@kernel
def apply_events(ev, t, y, phase, c, ev_t, ev_kind, n_ev):
    """Record the events of the mask ``ev`` at time t [s] (while there is room) and switch the
    phase; airway inlets: the flow through the throat, Q_in + Phi(x_min) . V', is set to zero at
    closure and opening (it is already small there; ``y`` is changed in place).
    Returns (phase, n_ev)."""
    ns = y.shape[0]
    for kind in (EV_IMPACT, EV_RELEASE, EV_CLOSE, EV_OPEN):
        if ev & (1 << kind):
            if n_ev < ev_t.shape[0]:
                ev_t[n_ev] = t
                ev_kind[n_ev] = kind
                n_ev += 1
            if kind == EV_CLOSE:
                phase = 0
            elif kind == EV_OPEN:
                phase = 1
            if ns > 4 and (kind == EV_CLOSE or kind == EV_OPEN):
                Pm1, Pm2 = basis_integral(throat(y[0], y[1], c)[1], c)
                y[4] = -(Pm1 * y[2] + Pm2 * y[3])
    return phase, n_ev
