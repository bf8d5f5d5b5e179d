"""Error-controlled time integration: Dormand-Prince 5(4) steps with dense output and events.

The default integrator of ``simulate`` (``rtol`` > 0; ``rtol`` = 0 takes the former fixed RK4
steps of ``simulate.integrate``).  Each step of the pair ``embedded_rk`` is accepted when its error
estimate, in the RMS norm over the state components with the scales rtol (S_i + |y_i|), is at
most 1 (S_i a characteristic size of component i, :func:`error_scales`); the next step comes
from Gustafsson's predictive controller (:func:`_controller`), between 0.2 and 5 times the last
and at most ``h_max``; after an event (and after Rosenbrock-W steps) the first trial step is the
one accepted after the last event of that kind (the step memory of :func:`step_memory`, which
spares the rejections of a step carried over from a different stretch).  The phase (open or
closed glottis) is frozen within a step, as in the fixed-step scheme; the gap of the dense output
at a quarter, a half, three quarters and the end of an accepted step is tested for an event
(closure, opening, impact, release), which is then located by bisection of the dense output to
``event_tol``; the step ends there, at the dense-output state, and the phase switches.  Output
samples are on the grid t = k ds (ds = dt x output_every) from the dense output; their
diagnostics (loads, flows, pressures) from one rate evaluation each, or, in a step without an
event, from a cubic through exact diagnostics: after two steps of the same smooth stretch (no
event and no Rosenbrock-W step since; out of contact; the gap changing by at most ``HIST_GAP`` of
itself, or the quadratic through the first three nodes extrapolated to the fourth
within ``HIST_TOL``), through those at the starts of the two steps before and at the ends of
this one, all of them evaluations the steps made anyway (no further evaluation); else, with more
than ``INTERP_MIN`` samples, through those at theta = 0, 1/3, 2/3 and 1 of the step (two
evaluations); in a step that ends at an event, with more than ``INTERP_EVENT`` samples, through
those at theta = 0 and 1/3, 2/3 and 1 of the part up to the event (three evaluations).  The phase and the contact state do not change within a
stretch, so the diagnostics are smooth there; the gap, x_min and Q_in are set from the dense state.

Airway inlets near closure: where ``tau_fraction`` tau (tau, the relaxation time of Q_in, at the
step's start) is below the proposed step, the Rosenbrock-W step of ``stiff_step`` is taken, the
gap advancing by at most ``GAP_GAIN`` x ``gap_fraction`` of itself, with its Jacobian where the
step is stiffest (the predicted end of a closing step), of rank one: the column of Q_in by one
forward difference, those of V' from it (the rate feels V' stiffly only through the flow through
the throat, Q_in + Phi(x_min) . V'), rescaled by the ratio of relaxation times for up to
``J_KEEP`` further steps of the same closing or opening.
Within that bound, and ending at the next sample time at the latest, its size is error-controlled
too: its embedded second-order solution estimates the error of the fold's state (V, V'), accepted
within ``W_RTOL`` x rtol (the inlet flow's fast relaxation after an opening, damped by the
L-stable step, is left out of the norm: resolving it cost many tiny steps and moved no measure).
"""
from __future__ import annotations

import math

import numpy as np

from ..physics.kernel import kernel
from ..physics.geometry import GC_L1, basis_integral, throat
from ..physics.model import D_TAU, evaluate
from .embedded_rk import ORDER_LOW, dense, dp_step
from .events import apply_events, events, locate_event
from .sample_diagnostics import _diag_row, _lagrange4, dense_diagnostics, extrapolation_agrees, output_buffers
from .stiff_step import ORDER_EMBEDDED, _power, copy_into, prepare, w_error, w_step, work_arrays

#: smallest step [s]: below it a run stops as blown up (the error estimate cannot be met)
H_MIN = 1e-14
#: the counts of ``integrate_adaptive`` (its ``stats``)
N_STATS = 6
#: a Rosenbrock-W step (4 to 6 rate evaluations) is taken where it is longer than W_GAIN
#: x tau_fraction x tau: the explicit pair takes 6 evaluations per step of at most about 3 tau (its
#: stability limit on the negative real axis), and its error control finds that limit by itself
W_GAIN = 1.0
#: the Rosenbrock-W steps advance the gap by at most GAP_GAIN x gap_fraction of itself (at most
#: GAP_FRACTION_MAX), twice the fixed-step scheme's bound: each takes its Jacobian where the step
#: is stiffest (the stiffness grows like 1/g^2 as the glottis closes), at the predicted end of a
#: closing step and at the start of an opening one, and ROS34PW2's stability function stays below
#: 1 in modulus with J up to 20 x stiffer than the true Jacobian but exceeds 2 with J 1.8 x softer
#: (the fixed-step scheme's J at the start of a closing step: 0.5 blew up there)
GAP_GAIN = 2.0
GAP_FRACTION_MAX = 0.5
#: the absolute part of the error scales, as a fraction of each component's characteristic size
ABS_FRACTION = 1e-3
#: a step with more samples than this takes their diagnostics from a cubic through exact ones at
#: theta = 0, 1/3, 2/3 and 1 of the step (two rate evaluations, those at its ends are the step's own)
INTERP_MIN = 2
#: ... and a step that ends at an event, with more than this many (three evaluations: at a third and
#: two thirds of the step up to the event and at the event, in the step's phase)
INTERP_EVENT = 3
#: the cubic through the diagnostics at earlier step starts is used where the gap changes by at
#: most this fraction of itself over its nodes (flow inlet at 2.8 m/s, 0.1 s: P_sub, about 1/g^2
#: near closure, was off by more than 1e-4 of its range at 89 of 5001 samples without this bound,
#: at 5 with it; tests/test_integrator_accuracy.py)
HIST_GAP = 0.3
#: ... or where the quadratic through the diagnostics at the three step starts, extrapolated to the
#: step's end, agrees with the exact ones there within this fraction of each column's size at the
#: four nodes: an error estimate at no cost, since with equal steps h the quadratic's extrapolation
#: error is h^3 |f'''| and the cubic's within the last interval at most 0.04 h^4 |f''''|, i.e. below
#: 0.04 h / l of it (l the length over which f''' changes; well under 1 where the cubic is fit at all)
HIST_TOL = 1e-2
#: the Jacobian of a Rosenbrock-W step: the column of Q_in (index J_COLQ) by a forward difference,
#: those of V1', V2' its multiples Phi(x_min) (the flow through the throat, Q_in + Phi(x_min) . V',
#: relaxes with tau; positions and P_sub are not stiff); the rest of the rate's dependence on V' (the
#: damping, the flow away from the throat) is left out, which a W-method allows (differencing the
#: V' columns too cost 2 more evaluations per step: 1.25e5 -> 1.13e5 per simulated second, cavity)
J_COLQ = 4
#: a differenced J serves up to this many further Rosenbrock-W steps of the same run (closing or
#: opening, no event, no explicit step between), rescaled by the ratio of the relaxation times
#: tau, whose inverse is the stiff eigenvalue (tau at the step's start, known from its first
#: stage; at a closing step's end extrapolated as tau g^2, which the stiffness outgrows nowhere)
J_KEEP = 3
#: the step memory (``step_memory``): index 0 the next trial step, index ev (an event mask, < 32)
#: the first explicit step after the last such event, H_AFTER_W after the last Rosenbrock-W step,
#: H_STIFF the next trial Rosenbrock-W step
N_MEM, H_AFTER_W, H_STIFF = 33, 1, 32
#: a remembered step that was accepted at once is stored at most MEM_GAIN times longer
MEM_GAIN = 1.25
#: the Rosenbrock-W steps' tolerance, as a multiple of rtol, calibrated at the default rtol on the
#: cavity's fold energy balance (tests/test_airways.py; mismatch / dissipated energy, bound 2e-4;
#: the former steps, bounded by the gap alone: 1.1e-4): 3.9e-5, 9.5e-5 and 1.4e-4 at W_RTOL = 3, 5
#: and 10, at 1.25e5, 1.21e5 and 1.16e5 rate evaluations per simulated second (cavity, 2.8 m/s)
W_RTOL = 3.0


def step_memory(h0: float) -> np.ndarray:
    """A fresh step memory of ``integrate_adaptive`` with the first trial step h0 [s]."""
    hmem = np.zeros(N_MEM)
    hmem[0] = h0
    return hmem


def error_scales(model) -> np.ndarray:
    """Size S_i of each state component below which its error is absolute (rtol S_i), relative
    (rtol |y_i|) above: ``ABS_FRACTION`` of a characteristic size, the gap for V2 [m], gap / l for
    V1 [rad], 2 pi f1 times these for the rates, gap x 10 m/s for Q_in [m^2/s], 100 Pa for P_sub
    (small, so that the small motions of an onset from rest or equilibrium keep their accuracy)."""
    p = model.params
    gap, l, om = p.geometry.gap, p.geometry.l, 2 * np.pi * p.structure.f1
    s = np.array([gap / l, gap, om * gap / l, om * gap, 10.0 * gap, 100.0])
    return ABS_FRACTION * s[:model.n_state]


@kernel
def _norm(err, y, ynew, scale, rtol, n):
    """RMS over the first n components of err_i / (rtol (S_i + max |y_i|)); inf if not finite."""
    acc = 0.0
    for i in range(n):
        sc = rtol * (scale[i] + max(abs(y[i]), abs(ynew[i])))
        acc += (err[i] / sc) ** 2
    e = math.sqrt(acc / n)
    return e if np.isfinite(e) else np.inf


@kernel
def _grid_time(k, ds, t_final, tiny):
    """The time of sample k, k ds [s], or the end of the run ``t_final`` where it rounds to it."""
    tk = k * ds
    return t_final if abs(tk - t_final) <= tiny else tk


@kernel(by_address=True)
def _store(i, t, y, w, phase, U0a, U0rate, QF, ps2, ps1, m, res, Hbuf, pbuf, dy, ts, ys, ws, phases, dg):
    """Store sample i at (t, y) with its diagnostics (one rate evaluation; NaN if not finite)."""
    ts[i] = t
    copy_into(ys[i], y)
    copy_into(ws[i], w)
    phases[i] = phase
    for r in range(y.shape[0]):
        if not np.isfinite(y[r]):
            return
    evaluate(y, t, U0a, U0rate, QF, ps2, ps1, phase, m, res, Hbuf, pbuf, dy)
    _diag_row(res, dy, y, t, U0a, U0rate, QF, dg[i])


@kernel
def _controller(en, hh, h_acc, en_acc, rejected, k):
    """The factor on the accepted step hh for the next one, from its error norm ``en`` and, if
    ``h_acc`` > 0, the step before it (size ``h_acc``, norm ``en_acc``) in the same stretch:
    Gustafsson's predictive controller as in RADAU5 (Gustafsson 1994, ACM TOMS 20; Hairer &
    Wanner, Solving ODEs II, IV.8), the smaller of the elementary factor 0.9 en^-1/5 and its
    extrapolation of the trend of the last two steps, (h_n / h_n-1) (en_n-1 / en_n)^1/5: it
    foresees a shrinking step (the error grows like 1/g^k towards closure), which the former PI
    control was rejected at about once a step; between 0.2 and 5, at most 1 after a rejection.
    ``k`` is the order of the error estimate plus 1 (5 for Dormand-Prince, 3 for ROS34PW2).
    (The extrapolation alone, also in growth, spared 5 % more rate evaluations on the flow inlet
    but moved the lung-side energy balance of tests/test_airways.py from 8.2e-7 to 1.1e-6 of the
    lung's work, beyond the test's 1e-6.)"""
    e = max(en, 1e-10)
    fac = 0.9 * e ** (-1.0 / k)
    if h_acc > 0.0:
        fac = min(fac, fac * (hh / h_acc) * (max(en_acc, 1e-10) / e) ** (1.0 / k))
    fac = min(5.0, max(0.2, fac))
    if rejected:
        fac = min(fac, 1.0)
    return fac


@kernel
def integrate_adaptive(y0, w0, phase0, t0, t1, t_final, ds, k0, hmem, U0a, U0rate, QF, ps2, ps1, gc, event_tol,
                       rtol, scale, h_max, V1_max, V2_max, m, n_grid, tau_fraction, gap_fraction):
    """Integrate from t0 to t1 with error control (see the module docstring).

    Samples are stored at t = k ds for k >= ``k0`` with t0 < t <= t1 (and at t0 if ``k0`` = 0),
    and at t1 if t1 is ``t_final`` off the grid.  ``hmem`` (``step_memory``, changed in place, so
    that the next call goes on from here) holds the next trial step [s] at index 0 and, at index
    ``ev`` (an event mask) and ``H_AFTER_W``, the first explicit step after the last such event
    and after the last Rosenbrock-W step (0 where there was none yet), at ``H_STIFF`` the next trial
    Rosenbrock-W step.
    Returns (ts, ys, ws, phases, n_out, ev_t, ev_kind, n_ev, y, w, phase, status, k, dg, h, stats):
    as ``simulate.integrate`` but ``k``, the index of the next sample, ``h`` the next trial step
    and ``stats`` = (accepted explicit steps, rejected steps of both kinds, accepted Rosenbrock-W
    steps, rate evaluations, those of them for the Jacobians, those for the samples' diagnostics).
    """
    ns = y0.shape[0]
    c = m[5]
    L1 = c[GC_L1]
    max_out = int((t1 - t0) / ds) + 4
    ts, ys, ws, phases, dg, ev_t, ev_kind, res, Hbuf, pbuf = output_buffers(max_out, ns, 4 * max_out + 64, n_grid)
    K, PW = np.zeros((7, ns)), np.zeros((7, 2))      # the stages' rates and powers
    tmp, ynew, yerr, ytry, dy, fi = np.empty(ns), np.empty(ns), np.empty(ns), np.empty(ns), np.empty(ns), np.empty(ns)
    dw, dwtry, wnew = np.empty(2), np.empty(2), np.empty(2)
    J, W, piv, KS = work_arrays(ns)
    yp, fp, pp = np.empty(ns), np.empty(ns), np.empty(2)     # the state, rate, powers where J is taken
    stats = np.zeros(N_STATS, dtype=np.int64)
    # diagnostics at theta = 0, 1/3, 2/3, 1 of an explicit step
    d0, d3 = np.empty(14), np.empty(14)
    # the cubic's nodes and values; the exact diagnostics at the last two step starts of the smooth
    # stretch (no event, no Rosenbrock-W step since) and their number
    tn, dn = np.empty(4), np.empty((4, 14))
    th_hist, d_hist = np.zeros(2), np.empty((2, 14))
    n_hist = 0
    y = y0.copy()
    w = w0.copy()
    phase = phase0
    t = t0
    h = min(hmem[0], h_max)
    k = k0
    n_out = 0
    n_ev = 0
    status = 0
    tiny = 1e-9 * ds
    if k == 0:
        _store(0, t, y, w, phase, U0a, U0rate, QF, ps2, ps1, m, res, Hbuf, pbuf, dy, ts, ys, ws, phases, dg)
        n_out = 1
        k = 1
    k1_ready = False
    tau = np.inf
    h_acc = 0.0        # the last accepted explicit step of this stretch and its error norm (0: none)
    en_acc = 1.0
    rejected = False
    j_ready = False    # J of a rejected Rosenbrock-W step, kept for the shorter one from the same state
    n_keep = 0         # the steps that may still rescale the last differenced J (closing_j, at tau_j)
    closing_j = False
    tau_j = 1.0
    rejected_w = False
    hw_acc = 0.0       # the last accepted Rosenbrock-W step of this run of them and its error norm
    enw_acc = 1.0
    mem = 0            # the step memory's index that the next accepted explicit step is to update
    after_w = False
    while t1 - t > tiny and status == 0:
        if not k1_ready:
            evaluate(y, t, U0a, U0rate, QF, ps2, ps1, phase, m, res, Hbuf, pbuf, K[0])
            PW[0, 0], PW[0, 1] = _power(y, K[0], res, m[7])
            tau = res[D_TAU] if (ns > 4 and phase == 1) else np.inf
            stats[3] += 1
            _diag_row(res, K[0], y, t, U0a, U0rate, QF, d0)
            k1_ready = True
        g_old, x_old = throat(y[0], y[1], c)
        ev = 0
        closing = False
        stiff = ns > 4 and phase == 1 and gap_fraction > 0.0 and np.isfinite(tau)
        hw = min(h, t1 - t)
        if stiff:
            # a Rosenbrock-W step advances the gap by at most GAP_GAIN gap_fraction of itself
            # and ends at the next sample time at the latest
            gdot = (x_old - L1) * y[2] + y[3]      # -dg/dt [m/s]
            closing = gdot > 0.0
            gf = min(GAP_GAIN * gap_fraction, GAP_FRACTION_MAX)
            hw = min(t1 - t, k * ds - t)
            if abs(gdot) * hw > gf * g_old:
                hw = max(gf * g_old / abs(gdot), 1e-6 * ds)
            # ... and it is taken where the explicit pair's step would be longer than W_GAIN
            # tau_fraction tau (its stability limit); within that bound, its own error control
            stiff = W_GAIN * tau_fraction * tau < min(hw, h)
        if stiff:
            hh = min(hw, hmem[H_STIFF]) if hmem[H_STIFF] > 0.0 else hw
            if not j_ready:
                # the Jacobian at the step's start, or at its end (positions advanced) if closing,
                # where the glottis is stiffest: ROS34PW2 is stable with J stiffer than the true
                # Jacobian, not softer (so it serves a retaken, shorter step too; one call site: a
                # second would be compiled again)
                copy_into(yp, y)
                copy_into(fp, K[0])
                copy_into(pp, PW[0])
                tj = t
                if closing:
                    yp[0] += hh * y[2]
                    yp[1] += hh * y[3]
                    tj = t + hh
                gj = throat(yp[0], yp[1], c)[0]
                if n_keep > 0 and closing == closing_j and gj > 0.0:
                    # the last step's J, rescaled to the relaxation time there: tau at this step's
                    # start, times (g_end / g)^2 if closing (tau falls like g^2 or slower: stiffer)
                    tau_new = tau * (gj / g_old) ** 2
                    for r in range(ns):
                        for q in range(ns):
                            J[r, q] *= tau_j / tau_new
                    tau_j = tau_new
                    n_keep -= 1
                else:
                    if closing:
                        stats[3] += 1
                        stats[4] += 1
                    # rank one: the column of the inlet flow Q_in, and those of V' from it
                    prepare(yp, tj, U0a, U0rate, QF, ps2, ps1, phase, m, res, Hbuf, pbuf, fp, J, tmp, fi, pp,
                            not closing, J_COLQ, J_COLQ + 1)
                    stats[3] += 1
                    stats[4] += 1
                    Pm1, Pm2 = basis_integral(throat(yp[0], yp[1], c)[1], c)
                    for r in range(ns):
                        J[r, 2] = Pm1 * J[r, J_COLQ]
                        J[r, 3] = Pm2 * J[r, J_COLQ]
                    tau_j = res[D_TAU] if closing else tau
                    closing_j = closing
                    n_keep = J_KEEP if (np.isfinite(tau_j) and tau_j > 0.0) else 0
                j_ready = True
            w_step(y, t, hh, U0a, U0rate, QF, ps2, ps1, phase, m, res, Hbuf, pbuf, K[0], J, PW[0], W, piv, KS,
                   tmp, fi, ynew, dw)
            stats[3] += 3
            w_error(KS, yerr)
            en = _norm(yerr, y, ynew, scale, W_RTOL * rtol, 4)
            if not en <= 1.0:
                stats[1] += 1
                hmem[H_STIFF] = hh * max(0.2, 0.9 * en ** (-1.0 / (ORDER_EMBEDDED + 1)))
                rejected_w = True
                if hmem[H_STIFF] < H_MIN:
                    status = 2
                continue
            hmem[H_STIFF] = hh * _controller(en, hh, hw_acc, enw_acc, rejected_w, ORDER_EMBEDDED + 1)
            hw_acc = hh
            enw_acc = en
            rejected_w = False
            j_ready = False
            stats[2] += 1
            n_hist = 0
            h_acc = 0.0
            after_w = True
            ev = events(g_old, throat(ynew[0], ynew[1], c)[0], gc, phase)
            hi = hh
            if ev != 0:
                # (the RK4 arrays are not used by a stiff step: scratch vectors stand in)
                hi, ev, n_b = locate_event(True, y, t, hh, U0a, U0rate, QF, ps2, ps1, phase, m, res, Hbuf, pbuf, dy,
                                           dy, dy, dy, dw, K[0], J, PW[0], W, piv, KS, fi, tmp, ytry, dwtry, ynew, dw,
                                           g_old, gc, c, event_tol, ev)
                stats[3] += 3 * n_b
            t_new = t + hi
            if abs(k * ds - t_new) <= tiny:
                t_new = k * ds
            if abs(t1 - t_new) <= tiny:
                t_new = t1
            for r in range(2):
                wnew[r] = w[r] + dw[r]
            k1_ready = False
        else:
            if after_w:
                # the first explicit step after Rosenbrock-W steps: as long as the last time
                after_w = False
                if hmem[H_AFTER_W] > 0.0:
                    h = hmem[H_AFTER_W]
                    mem = H_AFTER_W
            hh = min(h, t1 - t)
            j_ready = False
            n_keep = 0
            hw_acc = 0.0
            dp_step(y, t, hh, U0a, U0rate, QF, ps2, ps1, phase, m, res, Hbuf, pbuf, K, PW, tmp, ynew, yerr, dw)
            stats[3] += 6
            en = _norm(yerr, y, ynew, scale, rtol, ns)
            if not en <= 1.0:
                stats[1] += 1
                h = hh * max(0.2, 0.9 * en ** (-1.0 / (ORDER_LOW + 1)))
                rejected = True
                if h < H_MIN:
                    status = 2
                continue
            stats[0] += 1
            tau_next = res[D_TAU] if (ns > 4 and phase == 1) else np.inf
            _diag_row(res, K[6], ynew, t + hh, U0a, U0rate, QF, d3)     # the diagnostics at the step's end
            fac = _controller(en, hh, h_acc, en_acc, rejected, ORDER_LOW + 1)
            if mem > 0:
                # the step memory: the first accepted step after an event (or Rosenbrock-W steps),
                # at most MEM_GAIN times longer where it was accepted at once
                hmem[mem] = hh if rejected else hh * min(fac, MEM_GAIN)
                mem = 0
            h_acc = hh
            en_acc = en
            rejected = False
            h_next = min(hh * fac, h_max)
            # an event at a quarter, a half, three quarters or the end of the step, then bisection
            lo = 0.0
            hi = 1.0
            for q in range(1, 5):
                th = 0.25 * q
                if q == 4:
                    copy_into(ytry, ynew)
                else:
                    dense(th, hh, y, w, K, PW, ytry, dwtry)
                e = events(g_old, throat(ytry[0], ytry[1], c)[0], gc, phase)
                if e != 0:
                    ev = e
                    hi = th
                    break
                lo = th
            if ev != 0:
                while (hi - lo) * hh > event_tol:
                    mid = 0.5 * (lo + hi)
                    dense(mid, hh, y, w, K, PW, ytry, dwtry)
                    e = events(g_old, throat(ytry[0], ytry[1], c)[0], gc, phase)
                    if e != 0:
                        hi = mid
                        ev = e
                    else:
                        lo = mid
                dense(hi, hh, y, w, K, PW, ynew, wnew)
                t_new = t + hi * hh
            else:
                for r in range(2):
                    wnew[r] = w[r] + dw[r]
                t_new = t + hh if t1 - (t + hh) > tiny else t1
            # the samples within the step, from the dense output in the step's phase
            n_in = 0
            while (k + n_in) * ds <= t_new + tiny and n_out + n_in < max_out:
                n_in += 1
            # (not in contact: the peak stress, 10 x further off the reference with it; nor where the
            # gap changes by more than HIST_GAP of itself over the nodes, the loads growing like 1/g^2
            # towards closure, unless the extrapolation test finds them smooth)
            use_hist = ev == 0 and n_hist == 2 and d0[8] == 0.0 and (
                abs((x_old - L1) * y[2] + y[3]) * (t + hh - th_hist[0]) <= HIST_GAP * abs(g_old)
                or extrapolation_agrees(th_hist[0], th_hist[1], t, d_hist[0], d_hist[1], d0, t + hh, d3, HIST_TOL))
            if use_hist or n_in > (INTERP_MIN if ev == 0 else INTERP_EVENT):
                # their diagnostics: a cubic through exact ones, at the ends of this step and the two
                # before it in the same smooth stretch (no evaluation), else at theta = 0, 1/3, 2/3, 1
                # of the step (up to the event, hi: there in the step's phase, one more evaluation)
                if use_hist:
                    tn[0], tn[1], tn[2], tn[3] = th_hist[0], th_hist[1], t, t + hh
                    copy_into(dn[0], d_hist[0])
                    copy_into(dn[1], d_hist[1])
                    copy_into(dn[2], d0)
                    copy_into(dn[3], d3)
                else:
                    if ev != 0:
                        evaluate(ynew, t_new, U0a, U0rate, QF, ps2, ps1, phase, m, res, Hbuf, pbuf, dy)
                        _diag_row(res, dy, ynew, t_new, U0a, U0rate, QF, d3)
                        stats[3] += 1
                        stats[5] += 1
                    for q in range(2):
                        th = (q + 1) / 3.0 * hi
                        dense_diagnostics(th, hh, t, y, w, K, PW, U0a, U0rate, QF, ps2, ps1, phase, m, res,
                                          Hbuf, pbuf, dy, ytry, dwtry, dn[q + 1])
                        tn[q + 1] = t + th * hh
                    stats[3] += 2
                    stats[5] += 2
                    tn[0], tn[3] = t, t + hi * hh
                    copy_into(dn[0], d0)
                    copy_into(dn[3], d3)
                for _ in range(n_in):
                    tk = _grid_time(k, ds, t_final, tiny)
                    th = min((tk - t) / hh, hi)
                    dense(th, hh, y, w, K, PW, ytry, dwtry)
                    ts[n_out] = tk
                    copy_into(ys[n_out], ytry)
                    copy_into(ws[n_out], dwtry)
                    phases[n_out] = phase
                    _lagrange4(tk, tn, dn, dg[n_out])
                    # the columns that are functions of the state alone, exact: g, x_min, Q_in
                    dg[n_out, 0], dg[n_out, 1] = throat(ytry[0], ytry[1], c)
                    if ns > 4 and phase == 1:
                        dg[n_out, 10] = ytry[4]
                    n_out += 1
                    k += 1
            while k * ds <= t_new + tiny and n_out < max_out:
                tk = _grid_time(k, ds, t_final, tiny)
                th = min((tk - t) / hh, hi)
                dense(th, hh, y, w, K, PW, ytry, dwtry)
                _store(n_out, tk, ytry, dwtry, phase, U0a, U0rate, QF, ps2, ps1, m, res, Hbuf, pbuf, dy, ts, ys,
                       ws, phases, dg)
                stats[3] += 1
                stats[5] += 1
                n_out += 1
                k += 1
            if ev == 0:
                # first same as last: the last stage is the next step's first
                copy_into(K[0], K[6])
                copy_into(PW[0], PW[6])
                # the step's start joins the history of exact diagnostics (the last two step starts)
                th_hist[0], th_hist[1] = th_hist[1], t
                copy_into(d_hist[0], d_hist[1])
                copy_into(d_hist[1], d0)
                n_hist = min(n_hist + 1, 2)
                copy_into(d0, d3)
                tau = tau_next
            else:
                k1_ready = False
                n_hist = 0
            h = h_next
        copy_into(y, ynew)
        if ev != 0:
            # the located event: state there, phase switched (the step ends at the event); the next
            # explicit step as long as the first one after the last event of this kind
            phase, n_ev = apply_events(ev, t_new, y, phase, c, ev_t, ev_kind, n_ev)
            h_acc = 0.0
            hw_acc = 0.0
            n_keep = 0
            after_w = False
            if hmem[ev] > 0.0:
                h = hmem[ev]
            mem = ev
        copy_into(w, wnew)
        t = t_new
        if not k1_ready:
            # a Rosenbrock-W step or an event ended the step: samples at its end
            while abs(k * ds - t) <= tiny and n_out < max_out:
                _store(n_out, _grid_time(k, ds, t_final, tiny), y, w, phase, U0a, U0rate, QF, ps2, ps1, m, res,
                       Hbuf, pbuf, dy, ts, ys, ws, phases, dg)
                stats[3] += 1
                stats[5] += 1
                n_out += 1
                k += 1
        bad = abs(y[0]) > V1_max or abs(y[1]) > V2_max
        for r in range(ns):
            if not np.isfinite(y[r]):
                bad = True
        if bad:
            status = 2
    if status == 2 or (abs(t1 - t_final) <= tiny and (n_out == 0 or ts[n_out - 1] < t1 - tiny)):
        # a blow-up, or the end of the run off the sample grid
        if n_out < max_out:
            _store(n_out, t, y, w, phase, U0a, U0rate, QF, ps2, ps1, m, res, Hbuf, pbuf, dy, ts, ys, ws, phases,
                   dg)
            n_out += 1
    hmem[0] = h
    return ts, ys, ws, phases, n_out, ev_t, ev_kind, n_ev, y, w, phase, status, k, dg, h, stats
