"""Nonlinear time integration of the coupled fold-flow-contact model.

By default (numerics ``rtol`` > 0) :func:`simulate` integrates with error control: Dormand-Prince
5(4) steps with dense output for the samples and the events (``adaptive.py``); output samples are
on the grid t = k dt x output_every.  With ``rtol`` = 0 it takes the former fixed steps of
:func:`integrate` (which ``orbits.py`` uses), described here:

Classic RK4 with a fixed step ``dt`` for the state y = [V1, V2, V1', V2'].  The phase (open or
closed glottis) is frozen within a step; when a step crosses an event - the gap reaching the
closure gap g_c (the flow stops or restarts) or zero (impact starts or ends) - the step is cut
at the event time, located by bisection to ``event_tol``, the phase is switched and the rest of
the step is integrated, so output samples stay on the uniform grid t = k dt while the moments of
impact and release are hit to within ``event_tol``.  While the glottis is open and the gap is
below four closure gaps, where the flow force grows like 1/g^2, steps are split into
``near_closure_substeps`` sub-steps.  The last step is shortened so that a run ends exactly at
``duration``.

A run that produces a non-finite state, or a displacement far outside the channel, stops with
status ``blew_up`` and returns the data up to that point.

Airway inlets (``cavity``, ``pressure``; see ``airways.py``): the state has ``Model.n_state``
components (Q_in, and P_sub for the cavity).  The relaxation time tau of Q_in (inertance over
resistance) vanishes as the glottis closes: while open, where ``tau_fraction`` tau (tau from the
last stage of the previous step, which ends where the new one starts) is below the step, a
linearly implicit Rosenbrock-W step (``stiff_step.py``) is taken instead of RK4, the gap advancing
by at most ``gap_fraction`` of itself; ``gap_fraction`` = 0 splits the step into RK4 sub-steps of
``tau_fraction`` tau instead (the former scheme, |h lambda| <= 2 < 2.78).  The glottis counts as
closed below ``g_min``: the flow through the throat, Q_in + Phi(x_min) . V', already a small
fraction of its mean there, is set to zero and restarts from zero on opening; while closed, Q_in is
the air displaced by the fold upstream of the contact, -Phi(x_min) . V', P_sub loads the fold
upstream of the contact and a cavity keeps filling.
"""
from __future__ import annotations

import json
import math
import sys
import time as _time

import numpy as np
import xarray as xr

from ..physics.kernel import is_compiled, kernel
from .. import __version__
from ..physics.families import is_family
from ..physics.geometry import GC_L1, throat
from ..physics.model import D_TAU, Model, evaluate
from ..io.output import cf_attributes, params_attrs
from ..io.progress import WarmRate
from ..physics.params import ModelParams, ParameterError, check_range
from .rk4_step import _rk4
from .sample_diagnostics import _diag_row, diagnostics, output_buffers  # noqa: F401 (diagnostics: re-exported)
from .adaptive import N_STATS, error_scales, integrate_adaptive, step_memory
from .events import EV_CLOSE, EV_IMPACT, EV_OPEN, EV_RELEASE, apply_events, locate_event  # noqa: F401 (re-exported)
from .events import events as _events
from .stiff_step import _power, copy_into, prepare, w_step, work_arrays

STATUS_NAMES = {0: "ok", 2: "blew_up"}
#: largest number of stored samples of one run (about 5 GB of output at 30 variables)
MAX_SAMPLES = 2e7
#: largest error-controlled step, in periods of the first structural mode (1 / f1)
H_MAX_PERIODS = 0.05


@kernel
def _tau(y, t, U0a, U0rate, QF, ps2, ps1, phase, m, res, Hbuf, pbuf, dy):
    """Relaxation time of Q_in [s] at a state (inf for the flow inlet or a closed glottis)."""
    if y.shape[0] == 4 or phase == 0:
        return np.inf
    evaluate(y, t, U0a, U0rate, QF, ps2, ps1, phase, m, res, Hbuf, pbuf, dy)
    return res[D_TAU]


@kernel
def integrate(y0, w0, phase0, t0, t1, dt, n_step0, U0a, U0rate, QF, ps2, ps1, gc, event_tol, out_every,
              V1_max, V2_max, m, n_grid, n_sub, tau_fraction=0.5, gap_fraction=0.0):
    """Integrate from t0 to t1 (RK4, events); see the module docstring.

    The state length is y0's (``Model.n_state``).  Airway inlets: where ``tau_fraction`` tau is
    below the step, ``gap_fraction`` > 0 takes Rosenbrock-W steps (``stiff_step``) that advance
    the gap by at most that fraction; ``gap_fraction`` = 0 takes RK4 sub-steps of
    ``tau_fraction`` tau instead.

    ``w0`` holds the accumulated aerodynamic work and damping loss [J] at t0.
    Returns (ts, ys, ws, phases, n_out, ev_t, ev_kind, n_ev, y, w, phase, status, n_step, diag) where
    status is 0 (reached t1) or 2 (blew up); ``n_step0`` is the global index of the first step (output
    is stored when the global step index is a multiple of ``out_every``, and at t1).  ``diag`` holds
    the :func:`diagnostics` columns of each stored sample (NaN for a non-finite state), taken from the
    next step's first rate evaluation, which is at the sample's (t, y, phase): the same numbers as a
    separate evaluation, without its cost.
    """
    n_steps = int(math.ceil((t1 - t0) / dt - 1e-9))
    max_out = n_steps // out_every + 3
    ns = y0.shape[0]
    ts, ys, ws, phases, dg, ev_t, ev_kind, res, Hbuf, pbuf = output_buffers(max_out, ns, 4 * n_steps + 16, n_grid)
    pending = -1      # index of a stored sample whose diagnostics are still to be taken
    k1 = np.empty(ns)
    k2 = np.empty(ns)
    k3 = np.empty(ns)
    k4 = np.empty(ns)
    tmp = np.empty(ns)
    ynew = np.empty(ns)
    ytry = np.empty(ns)
    dw = np.empty(2)
    dwtry = np.empty(2)
    p1 = np.empty(2)
    J, W, piv, K = work_arrays(ns)
    f0 = np.empty(ns)
    p0 = np.empty(2)
    L1 = m[5][GC_L1]
    w = w0.copy()
    tau_est = -1.0
    c = m[5]
    y = y0.copy()
    phase = phase0
    t = t0
    n_out = 0
    n_ev = 0
    status = 0
    n_step = n_step0
    if n_step0 == 0:
        ts[0] = t
        copy_into(ys[0], y)
        copy_into(ws[0], w)
        phases[0] = phase
        n_out = 1
        pending = 0
    for s in range(n_steps):
        t_target = t0 + (s + 1) * dt
        if s == n_steps - 1 or t_target > t1:
            t_target = t1
        while t < t_target:
            h = t_target - t
            g_old = throat(y[0], y[1], c)[0]
            if phase == 1 and g_old < 4.0 * gc and n_sub > 1:
                # near closure the flow force grows like 1/g^2: sub-steps of dt/n_sub
                h = min(h, dt / n_sub)
                if t_target - (t + h) < 1e-9 * dt:
                    h = t_target - t
            stiff = False
            k1_ready = False
            if pending >= 0:
                # the first stage at a stored sample's state gives its diagnostics
                evaluate(y, t, U0a, U0rate, QF, ps2, ps1, phase, m, res, Hbuf, pbuf, k1)
                p1[0], p1[1] = _power(y, k1, res, m[7])
                _diag_row(res, k1, y, t, U0a, U0rate, QF, dg[pending])
                pending = -1
                k1_ready = True
            if ns > 4 and phase == 1:
                # airway inlets: the relaxation time of Q_in vanishes at closure (tau from the last
                # stage of the previous step, which ends where this one starts)
                if tau_est > 0.0:
                    tau = tau_est
                elif k1_ready:
                    tau = res[D_TAU]
                else:
                    tau = _tau(y, t, U0a, U0rate, QF, ps2, ps1, phase, m, res, Hbuf, pbuf, k1)
                    p1[0], p1[1] = _power(y, k1, res, m[7])
                    k1_ready = True
                if tau_fraction * tau < h and gap_fraction > 0.0:
                    # a Rosenbrock-W step, the gap advancing by at most gap_fraction of itself
                    # (dg/dt = -phi(x_min) . V'), so that its Jacobian stays representative
                    stiff = True
                    gt, xt = throat(y[0], y[1], c)
                    gdot = abs((xt - L1) * y[2] + y[3])
                    if gdot * h > gap_fraction * gt:
                        h = max(gap_fraction * gt / gdot, 1e-6 * dt)
                        if t_target - (t + h) < 1e-9 * dt:
                            h = t_target - t
                elif tau_fraction * tau < h:
                    h = max(tau_fraction * tau, 1e-6 * dt)
                    if t_target - (t + h) < 1e-9 * dt:
                        h = t_target - t
            if stiff:
                if k1_ready:
                    copy_into(f0, k1)
                    copy_into(p0, p1)
                prepare(y, t, U0a, U0rate, QF, ps2, ps1, phase, m, res, Hbuf, pbuf, f0, J, tmp, k1, p0, k1_ready, 0,
                        ns)
                w_step(y, t, h, U0a, U0rate, QF, ps2, ps1, phase, m, res, Hbuf, pbuf, f0, J, p0, W, piv, K, tmp,
                       k1, ynew, dw)
            else:
                _rk4(y, t, h, U0a, U0rate, QF, ps2, ps1, phase, m, res, Hbuf, pbuf, k1, k2, k3, k4, tmp, ynew, dw,
                     p1, k1_ready)
            tau_est = res[D_TAU] if (ns > 4 and phase == 1) else -1.0
            g_new = throat(ynew[0], ynew[1], c)[0]
            ev = _events(g_old, g_new, gc, phase)
            if ev == 0:
                copy_into(y, ynew)
                w += dw
                t = t + h if t_target - (t + h) > 1e-9 * dt else t_target
                continue
            hi, ev, _ = locate_event(stiff, y, t, h, U0a, U0rate, QF, ps2, ps1, phase, m, res, Hbuf, pbuf, k1, k2, k3,
                                     k4, p1, f0, J, p0, W, piv, K, k1, tmp, ytry, dwtry, ynew, dw, g_old, gc, c,
                                     event_tol, ev)
            copy_into(y, ynew)
            w += dw
            tau_est = -1.0
            t = t + hi if t_target - (t + hi) > 1e-9 * dt else t_target
            phase, n_ev = apply_events(ev, t, y, phase, c, ev_t, ev_kind, n_ev)
        n_step += 1
        bad = False
        for i in range(ns):
            if not np.isfinite(y[i]):
                bad = True
        if abs(y[0]) > V1_max or abs(y[1]) > V2_max:
            bad = True
        if bad or n_step % out_every == 0 or t >= t1:
            ts[n_out] = t
            copy_into(ys[n_out], y)
            copy_into(ws[n_out], w)
            phases[n_out] = phase
            pending = n_out
            n_out += 1
        if bad:
            status = 2
            break
    if pending >= 0:
        # the last sample (t1 or a blow-up): no step of this call starts there
        finite = True
        for i in range(ns):
            if not np.isfinite(y[i]):
                finite = False
        if finite:
            evaluate(y, t, U0a, U0rate, QF, ps2, ps1, phase, m, res, Hbuf, pbuf, k1)
            _diag_row(res, k1, y, t, U0a, U0rate, QF, dg[pending])
    return ts, ys, ws, phases, n_out, ev_t, ev_kind, n_ev, y, w, phase, status, n_step, dg


def check_inputs(model: Model, U0: float | None, duration: float, *, U0_end: float | None = None,
                 initial: str = "rest", perturbation: float = 1e-6, output_every: int = 1, y0=None,
                 P_lung: float | None = None, P_lung_end: float | None = None) -> tuple[float, float | None, str]:
    """(drive, drive_end, drive name 'U0' or 'P_lung') of a run of ``simulate``'s arguments, or a
    ParameterError naming the first argument out of range (before anything is compiled or run)."""
    p = model.params
    inlet = model.inlet
    if inlet == "pressure":
        if U0 is not None or U0_end is not None:
            raise ParameterError(f"U0 = {U0!r} is not allowed with inlet = 'pressure': give P_lung [Pa] instead")
        P_lung = p.airways.P_lung if P_lung is None else P_lung
        check_range("P_lung", P_lung, "Pa", 0.0, 1e5, lo_open=False)
        if P_lung_end is not None:
            check_range("P_lung_end", P_lung_end, "Pa", 0.0, 1e5, lo_open=False)
        drive, drive_end, drive_name = float(P_lung), P_lung_end, "P_lung"
    else:
        if P_lung is not None or P_lung_end is not None:
            raise ParameterError(f"P_lung = {P_lung!r} Pa is not allowed with inlet = {inlet!r}: "
                                 "it drives only inlet = 'pressure' (give U0 [m/s])")
        if U0 is None:
            raise ParameterError(f"U0 = None is not allowed with inlet = {inlet!r}: give U0 [m/s]")
        check_range("U0", U0, "m/s", 0.0, 100.0)
        if U0_end is not None:
            check_range("U0_end", U0_end, "m/s", 0.0, 100.0)
        drive, drive_end, drive_name = U0, U0_end, "U0"
    check_range("duration", duration, "s", 0.0, 1e3)
    if isinstance(output_every, bool) or int(output_every) != output_every or output_every < 1:
        raise ParameterError(f"output_every = {output_every!r} is out of range: must be a whole number >= 1")
    if initial not in ("rest", "equilibrium"):
        raise ParameterError(f"initial = {initial!r} is not allowed: must be one of rest, equilibrium")
    gap = p.geometry.gap
    if not (np.isfinite(perturbation) and abs(perturbation) < 0.5 * gap):
        raise ParameterError(f"perturbation = {perturbation!r} m is out of range: must be finite with "
                             f"|perturbation| < gap/2 = {0.5 * gap:g} m")
    ns = model.n_state
    if y0 is not None and (np.shape(y0) != (ns,) or not np.all(np.isfinite(np.asarray(y0, dtype=float)))):
        names = ["V1", "V2", "V1'", "V2'", "Q_in", "P_sub"][:ns]
        raise ParameterError(f"y0 = {y0!r} is not allowed: must be {ns} finite numbers [{', '.join(names)}]")
    n_samples = duration / p.numerics.dt / int(output_every)
    if n_samples > MAX_SAMPLES:
        raise ParameterError(
            f"output_every = {output_every!r} stores {n_samples:.3g} samples for duration = {duration!r} s: "
            f"must be >= {int(np.ceil(duration / p.numerics.dt / MAX_SAMPLES))} (at most {MAX_SAMPLES:.0e} samples)")
    return drive, drive_end, drive_name


def simulate(params: ModelParams | Model, U0: float | None, duration: float, *, U0_end: float | None = None,
             initial: str = "rest", perturbation: float = 1e-6, output_every: int = 1,
             progress: bool = False, y0=None, P_lung: float | None = None,
             P_lung_end: float | None = None) -> xr.Dataset:
    """Integrate the coupled model for ``duration`` seconds at reference flow velocity ``U0`` [m/s] (flow
    and cavity inlets) or lung pressure ``P_lung`` [Pa] (pressure inlet; ``U0`` then None).

    Parameters
    ----------
    params : ModelParams or an already built Model
    U0 : reference flow velocity [m/s]: the inlet flow per unit depth Q = U0 QF, QF = ``Model.flow_factor``
        the rest half-height at ``U0_reference`` (body_start: H0 - a(0); inlet: H0); for the cavity
        inlet the source's flow U_source = 2 h QF U0
    duration : simulated time [s]
    U0_end : if given, U0 ramps linearly from ``U0`` to ``U0_end`` over the run [m/s]
    initial : ``rest`` (V = 0, flow switched on at t = 0, as in the seed; airway inlets start with
        Q_in = 0 and an empty cavity, P_sub = 0) or ``equilibrium`` (the static equilibrium plus
        ``perturbation`` [m] of lift)
    output_every : store every N-th step
    y0 : explicit initial state (``Model.n_state`` numbers: V1, V2, V1', V2'[, Q_in[, P_sub]])
        (overrides ``initial``)
    P_lung, P_lung_end : lung pressure [Pa] of the pressure inlet and its ramp end (default: the
        parameter ``P_lung``)

    Returns
    -------
    xarray.Dataset on the coordinate ``time`` [s]; attrs ``status`` (ok / blew_up / failed),
    ``message``, ``n_impacts`` and every parameter.  A model family's parameters (``physics/families``)
    go to ``family_simulate.simulate_entry`` (driven by P_lung = P_sub; U0 must be None).
    """
    if is_family(params):
        from .family_simulate import simulate_entry
        return simulate_entry(params, U0, duration, U0_end=U0_end, initial=initial, perturbation=perturbation,
                              output_every=output_every, progress=progress, y0=y0, P_lung=P_lung,
                              P_lung_end=P_lung_end)
    model = params if isinstance(params, Model) else Model.from_params(params)
    p = model.params
    inlet = model.inlet
    ns = model.n_state
    drive, drive_end, drive_name = check_inputs(model, U0, duration, U0_end=U0_end, initial=initial,
                                                perturbation=perturbation, output_every=output_every, y0=y0,
                                                P_lung=P_lung, P_lung_end=P_lung_end)
    geo = model.geometry
    H0 = geo.H0
    U0_rate = 0.0 if drive_end is None else (drive_end - drive) / duration
    ps2, ps1 = model.static_psub_coef   # used by the kernel only with closed_static_pressure
    message = ""
    if y0 is not None:
        y = np.asarray(y0, dtype=float).copy()
    elif initial == "equilibrium" and inlet == "flow":
        from .equilibrium import static_equilibrium
        V_eq = static_equilibrium(model, U0)
        if V_eq is None:
            raise ParameterError(f"U0 = {U0!r} m/s has no static equilibrium to start from (divergence)")
        y = np.array([V_eq[0], V_eq[1] + perturbation, 0.0, 0.0])
    elif initial == "equilibrium":
        from .airways import equilibrium_state
        y = equilibrium_state(model, drive)
        if y is None:
            raise ParameterError(f"{drive_name} = {drive!r} has no static equilibrium to start from (divergence)")
        y[1] += perturbation
    else:
        y = np.zeros(ns)
    gc = p.numerics.g_closure if inlet == "flow" else p.airways.g_min
    phase = 1 if throat(y[0], y[1], geo.coef)[0] > gc else 0
    dt = p.numerics.dt
    margs = model.kernel_args()
    n_grid = geo.x.shape[0]
    V2_max = 20 * H0
    V1_max = 2.0
    seg = dt * max(1, round(0.05 / dt))    # progress segments of whole steps: samples stay on k dt
    t = 0.0
    n_step = 0
    chunks = []
    events = []
    w = np.zeros(2)
    status = 0
    num = p.numerics
    # error control (rtol > 0): the step memory (next trial step [s]...) and the counts of integrate_adaptive
    hmem, stats, scale = step_memory(dt), np.zeros(N_STATS, dtype=np.int64), error_scales(model)
    wall0 = _time.perf_counter()
    prog = _Progress(duration, wall0) if progress else None
    while t < duration and status == 0:
        t1 = min(duration, t + seg)
        if duration - t1 < 1e-12 * duration:
            t1 = duration
        if num.rtol > 0:
            (ts, ys, ws, ph, n_out, ev_t, ev_k, n_ev, y, w, phase, status, n_step, dg, h, st) = integrate_adaptive(
                y, w, phase, t, t1, duration, dt * int(output_every), n_step, hmem, drive, U0_rate, model.flow_factor,
                ps2, ps1, gc, num.event_tol, num.rtol, scale, H_MAX_PERIODS / p.structure.f1, V1_max, V2_max, margs,
                n_grid, p.airways.tau_fraction, p.airways.gap_fraction)
            stats += st
        else:
            (ts, ys, ws, ph, n_out, ev_t, ev_k, n_ev, y, w, phase, status, n_step, dg) = integrate(
                y, w, phase, t, t1, dt, n_step, drive, U0_rate, model.flow_factor, ps2, ps1, gc, num.event_tol,
                int(output_every), V1_max, V2_max, margs, n_grid, num.near_closure_substeps,
                p.airways.tau_fraction, p.airways.gap_fraction)
        # views: every call returns buffers of its own (the concatenation below copies them once)
        chunks.append((ts[:n_out], ys[:n_out], ph[:n_out], ws[:n_out], dg[:n_out]))
        events.append((ev_t[:n_ev], ev_k[:n_ev]))
        t = t1
        if prog is not None:
            prog.update(t)
    if status == 2:
        message = f"blew up at t = {chunks[-1][0][-1]:.6g} s (non-finite or runaway displacement)"
    ts = np.concatenate([c[0] for c in chunks])     # the last sample at duration exactly (both integrators)
    ys = np.concatenate([c[1] for c in chunks])
    ph = np.concatenate([c[2] for c in chunks])
    work = np.concatenate([c[3] for c in chunks])
    ev_t = np.concatenate([e[0] for e in events])
    ev_k = np.concatenate([e[1] for e in events])
    diag = np.concatenate([c[4] for c in chunks])     # NaN where the state is not finite
    ds = _dataset(model, ts, ys, ph, diag, work, ev_t, ev_k, drive, U0_rate, STATUS_NAMES[status], message,
                  initial if y0 is None else "given", time_wall=_time.perf_counter() - wall0,
                  duration=duration, drive_name=drive_name)
    if num.rtol > 0:
        ds.attrs.update(integrator=f"Dormand-Prince 5(4), rtol = {num.rtol:g}", n_steps_accepted=int(stats[0]),
                        n_steps_rejected=int(stats[1]), n_steps_stiff=int(stats[2]),
                        n_rate_evaluations=int(stats[3]))
    else:
        ds.attrs.update(integrator=f"RK4, fixed dt = {dt:g} s")
    return ds


#: seconds of wall time between two progress lines of :func:`simulate`
PROGRESS_INTERVAL = 3.0


class _Progress:
    """Progress lines of :func:`simulate` on stderr: ``simulated X of Y s, Z x real time, N s left``
    at most every PROGRESS_INTERVAL s (never for the final segment: the caller reports the result).
    The speed is measured from the end of the first segment on, since the first one includes the
    numba compilation or cache load; before a second segment has been timed the line says
    ``estimating``."""

    def __init__(self, duration: float, wall0: float):
        self.duration, self.last, self.rate = duration, wall0, WarmRate(duration)

    def update(self, t: float) -> None:
        now = _time.perf_counter()
        est = self.rate.update(now, t)
        if now - self.last < PROGRESS_INTERVAL or t >= self.duration:
            return
        self.last = now
        if est is not None:
            tail = f"{est[0]:.3g}x real time, {est[1]:.0f} s left"
        elif is_compiled():
            tail = "estimating the time left (the first segment includes the numba compilation)"
        else:
            tail = "estimating the time left"
        print(f"  simulated {t:.3f} of {self.duration:.3f} s, {tail}", file=sys.stderr, flush=True)


def _dataset(model, ts, ys, ph, diag, work, ev_t, ev_k, U0, U0_rate, status, message, initial, time_wall,
             duration, drive_name="U0") -> xr.Dataset:
    p = model.params
    gp = p.geometry
    l = gp.l
    h = gp.h
    V1, V2, V1d, V2d = ys[:, :4].T
    g = diag[:, 0]
    lift = -diag[:, 7]      # h * integral p dx         = F1 + F2
    moment = -diag[:, 6]    # h * integral (x - L1) p dx = l (F2 - F1)
    impacts = ev_t[ev_k == EV_IMPACT]
    releases = ev_t[ev_k == EV_RELEASE]
    rel = np.full(len(impacts), np.nan)
    for i, ti in enumerate(impacts):
        later = releases[releases > ti]
        if later.size and (i + 1 >= len(impacts) or later[0] <= impacts[i + 1]):
            rel[i] = later[0]

    def var(data, units, long_name, **kw):
        return ("time", np.asarray(data, dtype=float), {"units": units, "long_name": long_name, **kw})

    data = {
        "V1": var(V1, "rad", "rotation of the fold (generalized coordinate V1 of eq. 2)"),
        "V2": var(V2, "m", "lift of the fold (generalized coordinate V2 of eq. 2)"),
        "V1_dot": var(V1d, "rad s-1", "rotation rate"),
        "V2_dot": var(V2d, "m s-1", "lift rate"),
        "w1": var(V2 - l * V1, "m", "displacement of mass m1 at x = L1 - l (positive closes)"),
        "w2": var(V2 + l * V1, "m", "displacement of mass m2 at x = L1 + l (positive closes)"),
        "w1_dot": var(V2d - l * V1d, "m s-1", "velocity of mass m1"),
        "w2_dot": var(V2d + l * V1d, "m s-1", "velocity of mass m2"),
        "gap": var(g, "m", "minimum half-gap g of the channel (negative: penetration)"),
        "x_min": var(diag[:, 1], "m", "position of the minimum gap"),
        "glottal_area": var(2 * h * np.maximum(g, 0.0), "m2", "glottal area of both folds, 2 h max(g, 0)"),
        "flow_rate": var(2 * h * diag[:, 4], "m3 s-1", "volume flow rate through the narrowest point, both folds"),
        "x_FS": var(diag[:, 2], "m", "flow separation point x_FS, H(x_FS) = eta g (eq. 8)"),
        "P_sub": var(diag[:, 3], "Pa", "subglottal (inlet) pressure"),
        "F1": var(0.5 * (lift - moment / l), "N", "aerodynamic force at mass m1 (eq. 9)"),
        "F2": var(0.5 * (lift + moment / l), "N", "aerodynamic force at mass m2 (eq. 9)"),
        "contact_force": var(diag[:, 8], "N", "Hertz impact force F_H (eq. 10)"),
        "impact_stress": var(diag[:, 9], "Pa", "peak Hertz contact stress"),
        "is_open": var(diag[:, 5], "1", "glottis open (flow on) flag"),
        "in_contact": var((g < 0).astype(float), "1", "folds in contact flag"),
        "Q_in": var(2 * h * diag[:, 10], "m3 s-1", "inlet volume flow U_in = 2 h Q_in at x = -L0, both folds"),
        "Q_FS": var(2 * h * diag[:, 11], "m3 s-1", "volume flow at the separation point U_FS = 2 h Q(x_FS)"),
        "p_FS": var(diag[:, 12], "Pa", "pressure at the separation point (and downstream of it)"),
        "work_aero": var(work[:, 0], "J", "cumulative work of the aerodynamic forces on the fold"),
        "work_damping": var(work[:, 1], "J", "cumulative energy dissipated by structural damping"),
        "impact_time": ("impact", impacts, {"units": "s", "long_name": "time of each impact (contact start)"}),
        "release_time": ("impact", rel, {"units": "s", "long_name": "time of each release (contact end)"}),
    }
    if drive_name == "U0":
        data["U0"] = var(U0 + U0_rate * ts, "m s-1",
                         f"reference flow velocity U0: the inlet flow per unit depth of the half channel "
                         f"over {model.flow_factor * 1e3:.4g} mm, the channel's rest half-height at "
                         f"U0_reference = {p.fluid.U0_reference}")
        if p.airways.inlet == "cavity":
            data["U_source"] = var(2 * h * model.flow_factor * (U0 + U0_rate * ts), "m3 s-1",
                                   "volume flow of the source feeding the subglottal cavity")
    else:
        data["P_lung"] = var(U0 + U0_rate * ts, "Pa", "lung pressure")
    # time from the start of the run, a duration: no calendar date, so no standard_name "time" (which CF
    # reserves for "<unit> since <date>"); see io.output.run_to_file_layout for the file layout
    ds = xr.Dataset(data, coords={"time": ("time", ts, {"units": "s",
                                                         "long_name": "time since the start of the simulation"})})
    ds["time"].encoding["_FillValue"] = None    # CF: a coordinate has no missing values
    flat = p.flat()
    attrs = cf_attributes(
        "phonation_sweep nonlinear simulation",
        history=f"simulate({drive_name}={U0}, duration={duration}, initial={initial})",
        status=status, message=message, n_impacts=int(len(impacts)), preset=p.name,
        **{f"{drive_name}_start": float(U0), f"{drive_name}_end": float(U0 + U0_rate * duration)},
        initial=initial,
        duration=float(duration), dt=p.numerics.dt, H0=model.geometry.H0,
        contact_radius=model.geometry.shape.peak_radius(),
        wall_time=float(time_wall), params_json=json.dumps(flat), package_version=__version__)
    attrs.update(params_attrs(flat))
    ds.attrs.update(attrs)
    return ds
