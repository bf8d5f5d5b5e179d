"""The catalogue of glottal measures: units, long names, and why a measure is NaN for a run."""
from __future__ import annotations

import math

import numpy as np
import xarray as xr

#: every key of the :func:`vibration_measures` result and its unit ("" for flags and strings)
MEASURE_UNITS: dict[str, str] = {
    "F0": "Hz",
    "period": "s",
    "amplitude": "m",
    "amplitude_w1": "m",
    "amplitude_w2": "m",
    "open_quotient": "1",
    "closing_quotient": "1",
    "speed_quotient": "1",
    "MFDR": "m^3/s^2",
    "closure_flow_step": "m^3/s",
    "MADR": "m^2/s",
    "max_glottal_area": "m^2",
    "peak_impact_stress": "Pa",
    "mean_impact_stress": "Pa",
    "peak_penetration_over_radius": "1",
    "peak_contact_width": "m",
    "contact_time_per_period": "s",
    "impacts_per_period": "1",
    "SPL": "dB",
    "jitter": "%",
    "shimmer": "%",
    "mean_flow": "m^3/s",
    "mean_P_sub": "Pa",
    "transient_length": "s",
    "n_cycles": "1",
    "period_multiplicity": "1",
    "settled": "",
    "regular": "",
    "state": "",
    "nan_reason": "",
}

MEASURE_LONG_NAMES: dict[str, str] = {
    "F0": "fundamental frequency (cycle rate) of the settled oscillation",
    "period": "mean cycle period",
    "amplitude": "vibration amplitude: half peak-to-peak of the minimum half-gap g",
    "amplitude_w1": "half peak-to-peak of the displacement w1 (upstream mass)",
    "amplitude_w2": "half peak-to-peak of the displacement w2 (downstream mass)",
    "open_quotient": "open quotient: open time (g > 0) / period",
    "closing_quotient": "closing quotient: time from peak area to closure / period",
    "speed_quotient": "speed (skewing) quotient: opening time / closing time",
    "MFDR": "maximum flow declination rate, max of -dQ/dt of the flow band-limited to 5 kHz (default) in the closing phase",
    "closure_flow_step": "flow rate stopped abruptly at closure (last sample before Q = 0)",
    "MADR": "maximum area declination rate, max of -dA/dt per cycle",
    "max_glottal_area": "maximum glottal area per cycle",
    "peak_impact_stress": "peak impact stress per cycle",
    "mean_impact_stress": "impact stress averaged over the contact time",
    "peak_penetration_over_radius": "peak penetration delta = max(0, -g) per cycle over the fold's "
                                    "radius of curvature r at its peak (Hertz theory needs delta/r << 1)",
    "peak_contact_width": "width 2 sqrt(r delta) of the contact zone at the peak penetration per cycle",
    "contact_time_per_period": "time in contact per cycle",
    "impacts_per_period": "impacts per cycle",
    "SPL": "sound pressure level re 20 uPa of the radiated pressure (flow band-limited to 5 kHz by default) at the distance given",
    "jitter": "local jitter: mean |P_i - P_i-1| / mean P",
    "shimmer": "local shimmer: mean |A_i - A_i-1| / mean A",
    "mean_flow": "time-mean glottal volume flow over the settled cycles (the inlet flow Q_in if recorded)",
    "mean_P_sub": "time-mean subglottal pressure over the settled cycles (NaN for an inlet = flow run that "
                  "closes: not defined, see MEASURE_UNDEFINED)",
    "transient_length": "time from the start of the run to the start of the settled part",
    "n_cycles": "number of settled cycles averaged over",
    "period_multiplicity": "cycles per repeating pattern (1 = period one)",
    "settled": "the run reached a steady state (periodic or rest)",
    "regular": "settled, period one, and the same number of impacts in every cycle",
    "state": "periodic | subharmonic | rest | unsettled | ramp | blew_up | failed",
    "nan_reason": "the measures that are NaN and why they do not exist for this run (\"\" if none)",
}

#: measures that are not defined for a run of a given inlet (NaN there), with the reason
MEASURE_UNDEFINED: dict[str, dict[str, str]] = {
    "flow": {
        "mean_P_sub": "not defined for inlet = flow: the rigid flow source (the singular limit "
                      "V_sub -> 0) drives P_sub up without bound as the glottis closes, so its mean "
                      "is set by g_closure and grows as g_closure is reduced; use inlet = cavity or "
                      "pressure for a subglottal pressure",
    },
}


def undefined_measures(ds: xr.Dataset) -> dict[str, str]:
    """Measures reported as NaN for this run because they are not defined for its inlet, with the
    reason (name -> reason; empty for the cavity and pressure inlets, and for a flow-inlet run
    whose glottis never closes: its P_sub is then bounded and its mean well defined)."""
    undefined = dict(MEASURE_UNDEFINED.get(str(ds.attrs.get("param_inlet", "flow")), {}))
    if undefined and "gap" in ds.variables:
        g_closure = float(ds.attrs.get("param_g_closure", 0.0))
        if float(np.nanmin(np.asarray(ds["gap"].values, dtype=float))) > g_closure:
            return {}
    return undefined


_NUMERIC = [k for k, u in MEASURE_UNITS.items() if k not in ("settled", "regular", "state", "nan_reason")]

#: why the measures of a run in each state are NaN (the periodic states explain theirs one by one)
_WHY_NAN = {
    "rest": "no oscillation (the run is at rest), so no cycle to measure",
    "unsettled": "the run did not settle (no n_settle cycles alike within rtol)",
    "ramp": "the drive changes over the cycles (a ramp), so there is no steady state to average",
    "blew_up": "the simulation blew up (see the run's message attribute)",
    "failed": "the run failed or has non-finite samples (see the run's message attribute)",
}


def _explain(out: dict, why: dict[str, str] | None = None) -> dict:
    """Set ``nan_reason``: each NaN measure with the reason from ``why`` (by name), else the
    reason of the run's state."""
    why = {"peak_penetration_over_radius": "the run has no contact_radius attribute",
           "peak_contact_width": "the run has no contact_radius attribute", **(why or {})}
    groups: dict[str, list[str]] = {}
    for k in _NUMERIC:
        if isinstance(out[k], float) and math.isnan(out[k]):
            state_why = _WHY_NAN.get(out["state"], "not computable from this run")
            r = why.get(k, state_why) if out["state"] in ("periodic", "subharmonic", "rest") else state_why
            groups.setdefault(r, []).append(k)
    out["nan_reason"] = "; ".join(f"{', '.join(ks)}: {r}" for r, ks in groups.items())
    return out
