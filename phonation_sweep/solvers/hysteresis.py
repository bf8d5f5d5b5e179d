"""Onset and offset of vibration from slow up and down ramps of U0 in the nonlinear solver.

The run starts at the static equilibrium just below U0_crit, ramps U0 up to ``hi`` x U0_crit and
then, from the state reached, back down to ``lo`` x U0_crit.  The oscillation amplitude is the
peak-to-peak of the gap over a sliding window of a few periods; onset (offset) is the U0 where it
first rises above (last stays above) ``level`` x the mean gap.  If the fold still vibrates at the
end of the down ramp, the offset is censored: it is reported as a bound, ``U0_offset_below``
(the offset lies below the ramp's end), with ``U0_offset`` NaN, never as a value.  An offset clearly below the onset
(hysteresis), or an onset that jumps straight to impacts, marks a subcritical bifurcation.  A slow
ramp delays the apparent onset slightly (slow passage through a Hopf point), so onset >= U0_crit.
"""
from __future__ import annotations

import numpy as np

from ..physics.params import ParameterError
from .simulate import simulate


def _offset(down, window, level) -> dict:
    """Offset of a down ramp: the U0 [m/s] of the last sample whose sliding peak-to-peak gap is
    above ``level`` [m].  If the fold still vibrates in the ramp's last window the offset is
    censored: ``U0_offset`` is NaN and ``U0_offset_below`` the ramp's end (the offset lies below)."""
    a = _amplitude(down, window)
    above = np.nonzero(a > level)[0]
    n_win = max(int(window / float(down.attrs["dt"])), 3)
    end = float(down.U0.values[-1])
    if above.size and above[-1] >= a.size - n_win:
        return {"U0_offset": np.nan, "offset_censored": True, "U0_offset_below": end}
    return {"U0_offset": float(down.U0.values[above[-1]]) if above.size else np.nan,
            "offset_censored": False, "U0_offset_below": np.nan}


def down_ramp_offset(model, y0, U0_start: float, U0_end: float, ramp_time: float, level: float = 0.1) -> dict:
    """Offset [m/s] of a linear down ramp of U0 from ``U0_start`` to ``U0_end`` over ``ramp_time``
    seconds, started from the state ``y0`` (e.g. a periodic orbit); a censored offset is reported
    as a bound (``U0_offset_below``), never as a value.  Also ``rate`` [m/s per s]."""
    if not (0 < U0_end < U0_start):
        raise ParameterError(f"U0_end = {U0_end!r} m/s is out of range: must be > 0 and < U0_start = {U0_start!r}")
    down = simulate(model, U0_start, ramp_time, U0_end=U0_end, y0=y0, output_every=2)
    out = _offset(down, 3.0 / model.params.structure.f1, level * model.params.geometry.gap)
    out["rate"] = (U0_start - U0_end) / ramp_time
    out["status"] = down.attrs["status"]
    return out


def _amplitude(ds, window):
    g = ds.gap.values
    n = max(int(window / float(ds.attrs["dt"])), 3)
    from numpy.lib.stride_tricks import sliding_window_view
    if g.size < n:
        return np.zeros_like(g)
    w = sliding_window_view(g, n)
    amp = np.full(g.shape, np.nan)
    amp[n - 1:] = w.max(axis=1) - w.min(axis=1)
    return amp


def ramp_hysteresis(model, U0_crit: float, lo: float = 0.9, hi: float = 1.15, ramp_time: float = 1.0,
                    level: float = 0.1) -> dict:
    """Onset/offset velocities [m/s] and criticality from an up and a down ramp of U0."""
    f = model.params.structure.f1
    window = 3.0 / f
    up = simulate(model, lo * U0_crit, ramp_time, U0_end=hi * U0_crit, initial="equilibrium",
                  perturbation=1e-7, output_every=2)
    y_end = [float(up[v].values[-1]) for v in ("V1", "V2", "V1_dot", "V2_dot")]
    down = simulate(model, hi * U0_crit, ramp_time, U0_end=lo * U0_crit, y0=y_end, output_every=2)
    out = {"U0_onset": np.nan, "U0_offset": np.nan, "criticality": "unknown", "impacts_at_onset": False}
    if not (0 < lo < 1 < hi):
        raise ParameterError(f"lo = {lo!r}, hi = {hi!r} are out of range: need 0 < lo < 1 < hi (fractions of U0_crit)")
    gap = model.params.geometry.gap
    a_up = _amplitude(up, window)
    on = np.nonzero(a_up > level * gap)[0]
    if on.size:
        out["U0_onset"] = float(up.U0.values[on[0]])
        later = up.time.values > up.time.values[on[0]]
        out["impacts_at_onset"] = bool(np.any(up.in_contact.values[later][: int(window / float(up.attrs["dt"]) * 5)]))
    off = _offset(down, window, level * gap)
    out.update(off)
    if np.isfinite(out["U0_onset"]) and (np.isfinite(out["U0_offset"]) or off["offset_censored"]):
        # a censored offset lies below the ramp's end: the hysteresis is at least onset - bound
        hysteresis = out["U0_onset"] - (out["U0_offset"] if np.isfinite(out["U0_offset"]) else out["U0_offset_below"])
        out["criticality"] = "subcritical" if hysteresis > 0.01 * U0_crit or out["impacts_at_onset"] else "supercritical"
    elif not np.isfinite(out["U0_onset"]):   # why the criticality stays unknown
        out["reason"] = (f"no onset on the up ramp {lo * U0_crit:.4g} -> {hi * U0_crit:.4g} m/s in {ramp_time:g} s: "
                         f"the gap's peak-to-peak stayed below {level:g} x gap (a slow ramp delays the onset "
                         "past U0_crit, here beyond the ramp's end), so the criticality is unknown")
    else:
        out["reason"] = (f"no offset on the down ramp {hi * U0_crit:.4g} -> {lo * U0_crit:.4g} m/s: the gap's "
                         f"peak-to-peak never exceeded {level:g} x gap there, so the criticality is unknown")
    return out
