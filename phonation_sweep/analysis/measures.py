"""Glottal measures of a simulated run over its settled part.

Cycles are found from the upward crossings of the minimum half-gap ``gap`` through its mid-range
(with hysteresis, times interpolated linearly between samples).  Each cycle has a period P_i and
an amplitude A_i (half the peak-to-peak of ``gap`` within the cycle).  The run is *settled* when
over the last ``n_settle`` cycles the spread (max - min) of P and of A is below ``rtol`` times their
mean; a periodic orbit of period k cycles (k <= ``max_multiplicity``, e.g. period doubling) is
settled too, the spread then being taken over every k-th cycle.  The *transient* ends at the start
of the first window of cycles from which every later window is settled; the measures average over
the cycles from there to the end.  A run whose oscillation has died away below ``min_amplitude`` is
reported as settled at ``state = "rest"`` with zero amplitude, the time means (``mean_flow``,
``mean_P_sub``) over the rest, and NaN for the measures of a cycle, which do not exist there.

A run that does not settle, whose reference flow velocity ``U0`` changes by more than ``rtol`` over the
cycles that look settled (a ramp: ``state = "ramp"``), or whose ``status`` attribute is not
``"ok"`` gives
``settled = False`` and NaN for every number; :func:`vibration_measures` never raises for a bad
run, only for a Dataset that lacks the variables it needs.  ``nan_reason`` names every NaN measure
and why it does not exist ("" when there is none).  ``validity`` holds the checks of
:mod:`.validity` (a run that fails one keeps its numbers, flagged ``out_of_validity``); Praat's
acoustic measures, the flow-pulse measures and the contact quotient come from :mod:`.voice`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import xarray as xr

from .dataset import check_variables
from .measure_catalog import (MEASURE_LONG_NAMES, MEASURE_UNDEFINED, MEASURE_UNITS, _explain,  # noqa: F401
                              _NUMERIC, _WHY_NAN, undefined_measures)
from .validity import not_evaluated, run_validity

#: variables of the run Dataset the measures read
REQUIRED_VARIABLES = ("gap", "glottal_area", "flow_rate", "impact_stress", "in_contact", "w1", "w2")


def _empty(state: str, validity: dict | None = None) -> dict:
    out: dict = {k: math.nan for k in _NUMERIC}
    out.update(settled=False, regular=False, state=state)
    out = _explain(out)
    out["validity"] = validity if validity is not None else not_evaluated(state)
    return out


# ---------------------------------------------------------------------------------------------
def level_crossings(t: np.ndarray, x: np.ndarray, level: float, direction: str = "up") -> np.ndarray:
    """Times [s] where ``x`` crosses ``level`` (``"up"`` or ``"down"``), linearly interpolated."""
    y = np.asarray(x, dtype=float) - level
    if direction == "up":
        i = np.flatnonzero((y[:-1] < 0) & (y[1:] >= 0))
    elif direction == "down":
        i = np.flatnonzero((y[:-1] >= 0) & (y[1:] < 0))
    else:
        raise ValueError(f"direction = {direction!r}: must be 'up' or 'down'")
    frac = y[i] / (y[i] - y[i + 1])
    return t[i] + frac * (t[i + 1] - t[i])


def cycle_starts(t: np.ndarray, x: np.ndarray, hysteresis: float, level: float | None = None) -> np.ndarray:
    """Times [s] of the upward crossings of ``x`` through ``level`` (default: its mid-range over
    the second half of the record) that follow a dip below ``level - hysteresis``."""
    if level is None:
        tail = x[len(x) // 2:]
        level = 0.5 * (np.max(tail) + np.min(tail))
    y = x - level
    i = np.flatnonzero((y[:-1] < 0) & (y[1:] >= 0))
    if len(i) == 0:
        return np.empty(0)
    # keep a crossing only if the signal went below -hysteresis since the previous kept one
    below = y < -hysteresis
    last_below = np.maximum.accumulate(np.where(below, np.arange(len(y)), -1))
    keep, prev = [], -1
    for k in i:
        if last_below[k] > prev:
            keep.append(k)
            prev = k
    if not keep:
        return np.empty(0)
    i = np.asarray(keep)
    frac = y[i] / (y[i] - y[i + 1])
    return t[i] + frac * (t[i + 1] - t[i])


@dataclass
class _Cycles:
    start: np.ndarray   # (n+1,) boundaries [s]
    period: np.ndarray  # (n,)
    amplitude: np.ndarray  # (n,)


def _cycles(t, g, hysteresis) -> _Cycles:
    starts = cycle_starts(t, g, hysteresis)
    n = max(len(starts) - 1, 0)
    amp = np.empty(n)
    idx = np.searchsorted(t, starts)
    for k in range(n):
        seg = g[idx[k]:idx[k + 1]]
        amp[k] = 0.5 * np.ptp(seg) if len(seg) else 0.0
    return _Cycles(starts, np.diff(starts), amp)


def _window_pass(period, amplitude, n_settle, k, rtol) -> np.ndarray:
    """For each window of n_settle * k consecutive cycles: is every k-th cycle alike within rtol?"""
    W = n_settle * k
    if len(period) < W:
        return np.zeros(0, dtype=bool)
    out = np.ones(len(period) - W + 1, dtype=bool)
    for v in (period, amplitude):
        win = np.lib.stride_tricks.sliding_window_view(v, W)  # (nwin, W)
        mean = win.mean(axis=1)
        spread = np.ptp(win.reshape(len(win), n_settle, k), axis=1).max(axis=1)
        out &= spread <= rtol * np.abs(mean)
    return out


def _check_options(**opts) -> None:
    """Range checks of the measure options (ValueError naming the option, value and range)."""
    whole = {"n_settle": 2, "max_multiplicity": 1}
    for name, v in opts.items():
        if name in whole:
            if isinstance(v, bool) or not float(v).is_integer() or v < whole[name]:
                raise ValueError(f"{name} = {v!r} is out of range: must be a whole number >= {whole[name]}")
        elif not (np.isfinite(v) and v > 0) and not (name == "hysteresis" and v == 0):
            raise ValueError(f"{name} = {v!r} is out of range: must be > 0")


def vibration_measures(ds: xr.Dataset, *, n_settle: int = 5, rtol: float = 0.01,
                       max_multiplicity: int = 4, min_amplitude: float = 1e-7,
                       hysteresis: float = 0.05, open_threshold: float = 0.0,
                       distance: float = 0.2, bandwidth: float | None | str = "auto",
                       praat: bool = True) -> dict:
    """Glottal measures of a run Dataset over its settled part.

    Parameters
    ----------
    ds : xarray.Dataset
        A run from :func:`phonation_sweep.solvers.simulate.simulate` (needs ``time`` and the variables of
        ``REQUIRED_VARIABLES``; the ``impact`` dimension with ``impact_time``/``release_time`` is
        used for contact times when present, else ``in_contact``).
    n_settle : int
        Number of cycles (patterns) that must agree for the run to count as settled.
    rtol : float
        Relative tolerance on the spread of period and amplitude over those cycles [-].
    max_multiplicity : int
        Largest repeating pattern, in cycles, accepted as settled (2 = period doubling).
    min_amplitude : float
        Amplitude of ``gap`` [m] below which the fold counts as at rest.
    hysteresis : float
        Fraction of the half peak-to-peak of ``gap`` the signal must fall below the mid-range
        before the next upward crossing counts as a new cycle [-].
    open_threshold : float
        The glottis is open while ``gap > open_threshold`` [m].
    distance : float
        Distance [m] of the listener for ``SPL`` (monopole radiation, see :mod:`.sound`).
    bandwidth : float, None or "auto"
        ``auto`` (default): the raw flow (None) for runs of the cavity and pressure inlets, whose
        flow falls to zero smoothly at closure and whose raw SPL and MFDR converge
        (docs/verification.md), and 5 kHz for the flow inlet, whose flow stops with a step.
        Bandwidth [Hz] of the flow used for ``MFDR`` and ``SPL`` (see :func:`.sound.band_limited_flow`);
        NaN for both when the run is sampled below 4 x bandwidth.
    praat : bool
        Compute Praat's measures of the radiated sound (jitter_local, shimmer_local, HNR, CPPS:
        about 0.5 s a run); False leaves them NaN, "not asked for" (a sweep that stores none).

    Returns
    -------
    dict
        Keys of :data:`MEASURE_UNITS`; units there, meanings in :data:`MEASURE_LONG_NAMES`; and
        ``validity`` (dict: ok, state, checks, reasons; see :func:`.validity.run_validity`).
        ``amplitude`` is half the peak-to-peak of the minimum half-gap g (so it includes the
        penetration during contact).  ``MFDR`` is the largest -dQ/dt of the flow band-limited to
        ``bandwidth`` in the closing phase (peak area to closure, the abrupt stop of the flow at
        closure included, smoothed by the band limit); the size of that stop is also reported as
        ``closure_flow_step``.  Peak-type measures (max area, MFDR, MADR, peak impact
        stress) are the per-cycle maxima averaged over the settled cycles; the quotients are
        per-cycle values averaged.  Opening and closing phases are taken from the glottal area:
        opening from the instant the gap opens (or the area minimum, if the glottis does not
        close) to the area maximum, closing from the maximum to closure (or the next minimum).

    Raises
    ------
    ValueError
        If ``ds`` lacks a required variable, or an option is out of range (the message names it).
    """
    if isinstance(bandwidth, str):
        if bandwidth != "auto":
            raise ValueError(f"bandwidth = {bandwidth!r} is not allowed: must be a number [Hz], None or 'auto'")
        from .sound import auto_bandwidth
        bandwidth = auto_bandwidth(ds)
    _check_options(n_settle=n_settle, rtol=rtol, max_multiplicity=max_multiplicity,
                   min_amplitude=min_amplitude, hysteresis=hysteresis, distance=distance)
    check_variables(ds, REQUIRED_VARIABLES)
    status = str(ds.attrs.get("status", "ok"))
    if status != "ok":
        return _empty(status if status in ("blew_up", "failed") else "failed")
    t = np.asarray(ds["time"].values, dtype=float)
    g = np.asarray(ds["gap"].values, dtype=float)
    if len(t) < 4 or not (np.all(np.isfinite(g)) and np.all(np.isfinite(t))):
        return _empty("failed")

    half_range = 0.5 * np.ptp(g[len(g) // 2:])
    cyc = _cycles(t, g, max(hysteresis * half_range, 0.5 * min_amplitude))
    n = len(cyc.period)
    tail_amp = 0.5 * np.ptp(g[t >= t[-1] - 0.1 * (t[-1] - t[0])])
    if tail_amp < min_amplitude and (n == 0 or cyc.amplitude[-1] < min_amplitude
                                     or t[-1] - cyc.start[-1] > 2 * cyc.period[-1]):
        return _rest(ds, t, g, cyc, min_amplitude)

    settled, k, i0 = False, 1, 0
    for k in range(1, max_multiplicity + 1):
        ok = _window_pass(cyc.period, cyc.amplitude, n_settle, k, rtol)
        if len(ok) and ok[-1] and t[-1] - cyc.start[-1] <= 2 * cyc.period[-1]:
            bad = np.flatnonzero(~ok)
            i0 = int(bad[-1] + 1) if len(bad) else 0
            settled = True
            break
    if not settled:
        return _empty("unsettled", run_validity(ds, amplitudes=cyc.amplitude, rtol=rtol))
    # whole patterns only, so that averages do not favour one phase of a period-k orbit
    n_used = ((n - i0) // k) * k
    i0 = n - n_used
    for drive in ("U0", "P_lung"):
        if drive in ds.variables:
            u = np.asarray(ds[drive].values, dtype=float)[t >= cyc.start[i0]]
            if np.ptp(u) > rtol * abs(np.mean(u)):
                # the drive (U0 or P_lung) changes over the "settled" cycles
                return _empty("ramp", run_validity(ds, cyc.start[i0], cyc.start[-1], cyc.amplitude, rtol))
    out = _cycle_measures(ds, t, g, cyc, i0, open_threshold, bandwidth)
    why = out.pop("_why")
    out["SPL"], why["SPL"] = _spl(ds, cyc.start[i0], cyc.start[-1], distance, bandwidth)
    from .voice import PRAAT_KEYS, settled_sound_measures
    if praat:
        sound, why_sound = settled_sound_measures(ds, cyc.start[i0], cyc.start[-1], distance)
    else:
        sound, why_sound = dict.fromkeys(PRAAT_KEYS, math.nan), "not asked for (praat=False)"
    out.update(sound)
    why.update(dict.fromkeys(sound, why_sound))
    out["transient_length"] = float(cyc.start[i0] - t[0])
    out["n_cycles"] = float(n_used)
    out["period_multiplicity"] = float(k)
    out["settled"] = True
    out["state"] = "periodic" if k == 1 else "subharmonic"
    same_impacts = out.pop("_same_impacts")
    out["regular"] = bool(k == 1 and same_impacts)
    out = _explain(out, why, ds)
    # the growth check compares like phases of a period-k pattern: every k-th cycle
    out["validity"] = run_validity(ds, cyc.start[i0], cyc.start[-1], cyc.amplitude[i0:][::-k][::-1], rtol)
    return out


def _spl(ds, t0: float, t1: float, distance: float, bandwidth) -> tuple[float, str]:
    """SPL [dB re 20 uPa] of the radiated pressure over [t0, t1], and why it is NaN (no air
    density, sampled too coarsely for the band limit) or ""."""
    from .sound import P_REF, radiated_pressure

    try:
        p = radiated_pressure(ds, distance, bandwidth)
    except ValueError as exc:
        return math.nan, str(exc)
    part = p.sel(time=slice(t0, t1)).values
    rms = float(np.sqrt(np.mean((part - part.mean()) ** 2))) if len(part) else 0.0
    return (20 * math.log10(rms / P_REF) if rms > 0 else -math.inf), ""


def _time_means(ds, span: np.ndarray) -> dict:
    """``mean_flow`` (the inlet flow Q_in if recorded, else the throat flow) and ``mean_P_sub``
    over the samples ``span`` (NaN for mean_P_sub if the run has no P_sub)."""
    flow = ds["Q_in"] if "Q_in" in ds.variables else ds["flow_rate"]
    mean_flow = float(np.asarray(flow.values, dtype=float)[span].mean()) if span.any() else math.nan
    mean_psub = (float(np.asarray(ds["P_sub"].values, dtype=float)[span].mean())
                 if "P_sub" in ds.variables and span.any() and "mean_P_sub" not in undefined_measures(ds)
                 else math.nan)
    return {"mean_flow": mean_flow, "mean_P_sub": mean_psub}


def _rest(ds, t, g, cyc, min_amplitude) -> dict:
    out = _empty("rest")
    above = np.flatnonzero(np.abs(g - g[-1]) >= min_amplitude)
    t_rest = t[above[-1]] if len(above) else t[0]
    area = np.asarray(ds["glottal_area"].values, dtype=float)
    stress = np.asarray(ds["impact_stress"].values, dtype=float)
    tail = t >= t_rest
    in_c = tail & (np.asarray(ds["in_contact"].values) > 0.5)
    out.update(amplitude=0.0, amplitude_w1=0.0, amplitude_w2=0.0,
               max_glottal_area=float(area[tail].max()), peak_impact_stress=float(stress[tail].max()),
               mean_impact_stress=float(stress[in_c].mean()) if in_c.any() else 0.0,
               **_penetration(ds, float(max(-g[tail].min(), 0.0))),
               **_time_means(ds, tail),
               contact_time_per_period=math.nan, impacts_per_period=0.0,
               transient_length=float(t_rest - t[0]), n_cycles=0.0, settled=True)
    out = _explain(out, {"SPL": "no oscillation (the run is at rest), so no sound (its level is -inf dB)"}, ds)
    out["validity"] = run_validity(ds, t_rest, t[-1])
    return out


def contact_intervals(ds, t) -> np.ndarray:
    """(m, 2) contact intervals [s], from the impact events if present, else from in_contact."""
    if "impact_time" in ds.variables:
        a = np.asarray(ds["impact_time"].values, dtype=float)
        b = np.asarray(ds["release_time"].values, dtype=float) if "release_time" in ds.variables \
            else np.full_like(a, np.nan)
        b = np.where(np.isfinite(b), b, t[-1])
        keep = np.isfinite(a)
        return np.column_stack([a[keep], b[keep]])
    c = np.asarray(ds["in_contact"].values) > 0.5
    edges = np.diff(c.astype(int))
    on = list(t[1:][edges == 1])
    off = list(t[1:][edges == -1])
    if c[0]:
        on.insert(0, t[0])
    if c[-1]:
        off.append(t[-1])
    return np.column_stack([on, off]) if on else np.zeros((0, 2))


def _cycle_measures(ds, t, g, cyc: _Cycles, i0: int, open_threshold: float, bandwidth) -> dict:
    """Per-cycle quantities averaged over cycles i0..n-1."""
    edges = cyc.start[i0:]
    P = cyc.period[i0:]
    A = cyc.amplitude[i0:]
    nc = len(P)
    lo, hi = np.searchsorted(t, edges[:-1]), np.searchsorted(t, edges[1:])

    area = np.asarray(ds["glottal_area"].values, dtype=float)
    Q = np.asarray(ds["flow_rate"].values, dtype=float)
    stress = np.asarray(ds["impact_stress"].values, dtype=float)
    w1 = np.asarray(ds["w1"].values, dtype=float)
    w2 = np.asarray(ds["w2"].values, dtype=float)
    dA = np.gradient(area, t)
    # flow declination of the band-limited flow (see sound.band_limited_flow): the model stops the
    # flow abruptly at closure (g < g_closure), a step that would make a dt-dependent spike in dQ/dt
    from .sound import band_limited_flow
    from .voice import contact_quotient, flow_measures
    try:
        Qf = band_limited_flow(ds, bandwidth)
        decl, no_mfdr = -np.diff(Qf) / np.diff(t), "no closing phase in the settled cycles"
    except ValueError as exc:
        Qf, decl, no_mfdr = Q, np.full(len(t) - 1, np.nan), str(exc)
    step = np.where((Q[:-1] > 0) & (Q[1:] <= 0), Q[:-1], 0.0)

    def per_cycle(f):
        return np.array([f(slice(a, b)) for a, b in zip(lo, hi)])

    # opening/closing instants around each area peak
    ups = level_crossings(t, g, open_threshold, "up")
    downs = level_crossings(t, g, open_threshold, "down")
    i_pk = per_cycle(lambda s: s.start + int(np.argmax(area[s])))
    t_pk = t[i_pk]
    oq, clq, sq = np.full(nc, np.nan), np.full(nc, np.nan), np.full(nc, np.nan)
    mfdr = np.full(nc, np.nan)
    def window(a, b):
        """Sample slice of the open interval (a, b) [s]."""
        return slice(np.searchsorted(t, a, "right"), np.searchsorted(t, b, "left"))

    def area_minimum(a, b):
        s = window(a, b)
        return t[s.start + int(np.argmin(area[s]))] if s.stop > s.start else np.nan

    for j in range(nc):
        if g[i_pk[j]] <= open_threshold:
            oq[j] = 0.0  # closed through the whole cycle
            continue
        # opening before and closure after the peak, searched one period either side; if the
        # glottis does not close, the area minima stand in for them
        k = np.searchsorted(ups, t_pk[j])
        t_open = ups[k - 1] if k > 0 and ups[k - 1] > t_pk[j] - P[j] else area_minimum(t_pk[j] - P[j], t_pk[j])
        k = np.searchsorted(downs, t_pk[j], "right")
        t_close = (downs[k] if k < len(downs) and downs[k] < t_pk[j] + P[j]
                   else area_minimum(t_pk[j], t_pk[j] + P[j]))
        T_o, T_c = t_pk[j] - t_open, t_close - t_pk[j]
        # sample intervals [t_k, t_k+1] inside [t_pk, t_close]
        mfdr[j] = np.max(decl[i_pk[j]:np.searchsorted(t, t_close, "right") - 1], initial=-np.inf)
        oq[j] = _open_time(t, g, edges[j], edges[j + 1], open_threshold) / P[j]
        clq[j] = T_c / P[j]
        sq[j] = T_o / T_c if T_c > 0 else np.nan

    contacts = contact_intervals(ds, t)
    overlap = np.zeros(nc)
    n_imp = np.zeros(nc)
    for a, b in contacts:
        overlap += np.clip(np.minimum(b, edges[1:]) - np.maximum(a, edges[:-1]), 0, None)
    if len(contacts):
        n_imp = np.histogram(contacts[:, 0], bins=edges)[0].astype(float)
    t_contact = overlap.sum()
    in_c = np.asarray(ds["in_contact"].values) > 0.5
    sel = (t >= edges[0]) & (t <= edges[-1]) & in_c
    mean_stress = float(stress[sel].mean()) if sel.any() else 0.0

    Pm = float(P.mean())
    span = (t >= edges[0]) & (t < edges[-1])
    why = {"jitter_gap": "one settled cycle only", "shimmer_gap": "one settled cycle only",
           "mean_P_sub": undefined_measures(ds).get("mean_P_sub", "the run has no P_sub variable"),
           "MFDR": no_mfdr,
           "speed_quotient": "no closing time in the cycles"}
    return {
        "F0": 1.0 / Pm,
        "period": Pm,
        "amplitude": float(A.mean()),
        "amplitude_w1": float(per_cycle(lambda s: 0.5 * np.ptp(w1[s])).mean()),
        "amplitude_w2": float(per_cycle(lambda s: 0.5 * np.ptp(w2[s])).mean()),
        "open_quotient": _nanmean(oq),
        "closing_quotient": _nanmean(clq),
        "speed_quotient": _nanmean(sq),
        "MFDR": _finite_mean(mfdr),
        "closure_flow_step": float(per_cycle(lambda s: np.max(step[s.start:s.stop - 1], initial=0.0)).mean()),
        "MADR": float(per_cycle(lambda s: np.max(-dA[s])).mean()),
        "max_glottal_area": float(area[i_pk].mean()),
        "peak_impact_stress": float(per_cycle(lambda s: np.max(stress[s])).mean()),
        **_penetration(ds, per_cycle(lambda s: max(-np.min(g[s]), 0.0))),
        "mean_impact_stress": mean_stress,
        "contact_time_per_period": float(t_contact / nc),
        "impacts_per_period": float(n_imp.mean()),
        "jitter_gap": 100.0 * float(np.mean(np.abs(np.diff(P)))) / Pm if nc > 1 else math.nan,
        "shimmer_gap": 100.0 * float(np.mean(np.abs(np.diff(A)))) / float(A.mean()) if nc > 1 else math.nan,
        **flow_measures(t, Q, np.gradient(Qf, t) if np.isfinite(decl).all() else np.full(len(t), np.nan),
                        lo, hi, P),
        "CQ_contact": contact_quotient(t, _contact_width(ds, g), lo, hi),
        **_time_means(ds, span),
        "_same_impacts": bool(np.all(n_imp == n_imp[0])),
        "_why": why,
    }


def _penetration(ds, delta) -> dict:
    """delta_max / r and the contact width 2 sqrt(r delta_max), averaged over the cycles' peak
    penetrations ``delta`` [m]; r is the run's ``contact_radius`` attribute (NaN without it)."""
    r = float(ds.attrs.get("contact_radius", math.nan))
    d = np.atleast_1d(np.asarray(delta, dtype=float))
    if not (math.isfinite(r) and r > 0):
        return {"peak_penetration_over_radius": math.nan, "peak_contact_width": math.nan}
    return {"peak_penetration_over_radius": float(np.mean(d / r)),
            "peak_contact_width": float(np.mean(2.0 * np.sqrt(r * d)))}


def _contact_width(ds, g) -> np.ndarray:
    """The EGG-like contact signal: width 2 sqrt(r delta) of the contact zone [m] (delta = max(0, -g);
    the penetration itself if the run has no contact_radius)."""
    r = float(ds.attrs.get("contact_radius", math.nan))
    delta = np.maximum(-g, 0.0)
    return 2.0 * np.sqrt(r * delta) if math.isfinite(r) and r > 0 else delta


def _finite_mean(v) -> float:
    v = np.asarray(v, dtype=float)
    return float(v[np.isfinite(v)].mean()) if np.isfinite(v).any() else math.nan


def _nanmean(v) -> float:
    return float(np.nanmean(v)) if np.isfinite(v).any() else math.nan


def _open_time(t, g, t0, t1, threshold) -> float:
    """Time [s] within [t0, t1] during which the linear interpolant of g exceeds threshold."""
    inner = slice(np.searchsorted(t, t0, "right"), np.searchsorted(t, t1, "left"))
    tt = np.concatenate(([t0], t[inner], [t1]))
    y = np.interp(tt, t, g) - threshold
    y0, y1, dt = y[:-1], y[1:], np.diff(tt)
    both = (y0 > 0) & (y1 > 0)
    mixed = (y0 > 0) != (y1 > 0)
    frac = np.zeros_like(dt)
    frac[both] = 1.0
    m = mixed
    pos = np.where(y0[m] > 0, y0[m], y1[m])
    frac[m] = pos / (np.abs(y0[m]) + np.abs(y1[m]))
    return float(np.sum(frac * dt))


def growth_rate_and_frequency(ds: xr.Dataset, V2_eq: float, t0: float, t1: float) -> tuple[float, float]:
    """Exponential growth rate sigma [1/s] and frequency [Hz] of a small oscillation of the lift
    about its equilibrium ``V2_eq`` [m]: a straight-line fit of log(peak) against time over the
    peaks of V2 - V2_eq in (t0, t1) [s], and the mean peak spacing.  To compare a run started at
    the equilibrium with a small perturbation with the leading eigenvalue (sigma + i 2 pi f)."""
    from scipy.signal import find_peaks

    t = ds.time.values
    v = ds.V2.values - V2_eq
    pk, _ = find_peaks(v)
    sel = (t[pk] > t0) & (t[pk] < t1)
    tp, ap = t[pk][sel], v[pk][sel]
    if tp.size < 3:
        raise ValueError(f"{tp.size} peaks of V2 in ({t0:g}, {t1:g}) s: too few to fit a growth rate")
    return float(np.polyfit(tp, np.log(ap), 1)[0]), float(1 / np.mean(np.diff(tp)))
