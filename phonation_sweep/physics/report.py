"""Every resolved parameter and derived quantity of a parameter set, in SI units."""
from __future__ import annotations

import numpy as np

from .families import is_family
from .model import Model
from .params import PARAM_UNITS, ModelParams
from .structure import in_vacuo_modes


def resolved_parameters(params: ModelParams) -> dict:
    """A dict under the seed's symbols where it has one (L, l, L1, L0, L2, H0, h, rho, nu, eta,
    gap, kH), the structural matrices M, K, B in V = [V1, V2], the in-vacuo natural frequencies
    [Hz] and bandwidths [Hz], the rest channel profile x, H [m] and dH_dV (2 x len(x)), plus every
    parameter by its flat name and where preset values come from.  ``U0_reference`` and
    ``flow_factor`` (top level) give the conversion of U0 to the inlet flow rate per unit depth,
    Q = U0 * flow_factor: it is U0 * H0 only when ``U0_reference`` is ``inlet``.  A model family's
    parameters give that family's quantities (``families.family_report``)."""
    if is_family(params):
        from .families import family_report
        return family_report(params)
    model = Model.from_params(params)
    gp, st, geo = params.geometry, model.structure, model.geometry
    modes = in_vacuo_modes(st.M, st.B, st.K)
    m1, m2, m3 = st.mass.three_masses(gp.l)
    out = {
        "preset": params.name,
        "L": gp.L, "l": gp.l, "L1": gp.L1, "L0": gp.L0, "L2": gp.L2, "H0": geo.H0, "h": gp.h,
        "rho": params.fluid.rho, "nu": params.fluid.nu, "eta": params.fluid.eta, "gap": gp.gap,
        "kH": params.contact.kH,
        "flow_factor": model.flow_factor, "peak_radius": geo.shape.peak_radius(),
        "U0_reference": params.fluid.U0_reference,
        "flow_rate_conversion": ("inlet flow rate per unit depth Q = U0 * flow_factor [m^2/s]; "
                                 "flow_factor is the rest half-height at the point U0_reference names "
                                 "(inlet: H0; body_start: H0 - a(0)), so Q = U0 * H0 only for inlet"),
        "M": st.M, "K": st.K, "B": st.B,
        "natural_frequencies": modes["natural_frequencies"],
        "bandwidths": modes["bandwidths"],
        "mode_shapes": modes["mode_shapes"],
        "mass": st.mass.m, "static_moment": st.mass.S, "moment_of_inertia": st.mass.I,
        "m1": m1, "m2": m2, "m3": m3, "k1": st.k1, "k2": st.k2, "eps1": st.eps1, "eps2": st.eps2,
        "shape_pieces": geo.shape.pieces,
        "x": geo.x, "H": geo.height(), "dH_dV": geo.dH_dV(),
        "units": {"L": "m", "l": "m", "L1": "m", "L0": "m", "L2": "m", "H0": "m", "h": "m",
                  "rho": "kg/m^3", "nu": "m^2/s", "eta": "1", "gap": "m", "kH": "N m^-3/2",
                  "M": "[[kg m^2, kg m], [kg m, kg]]", "K": "[[N m, N], [N, N/m]]",
                  "B": "[[N m s, N s], [N s, N s/m]]", "natural_frequencies": "Hz",
                  "bandwidths": "Hz", "x": "m", "H": "m", "dH_dV": "[m/rad, 1]",
                  "mass": "kg", "static_moment": "kg m", "moment_of_inertia": "kg m^2",
                  "m1": "kg", "m2": "kg", "m3": "kg",
                  "k1": "N/m", "k2": "N/m", "eps1": "1/s", "eps2": "s", "flow_factor": "m",
                  "peak_radius": "m"},
        "parameters": params.flat(),
        "parameter_units": dict(PARAM_UNITS),
    }
    try:
        from .presets import preset_origins
        out["origins"] = preset_origins(params.name)
    except Exception:   # a custom parameter set has no recorded origins
        out["origins"] = {}
    try:
        from .presets import preset_calibration
        cal = preset_calibration(params.name)
    except Exception:   # not a preset
        cal = None
    if cal is not None:
        out["calibration"] = cal
    return out


def format_table(d: dict) -> str:
    """A readable text version of :func:`resolved_parameters`: derived quantities with units,
    then every parameter with its unit and origin (the profile arrays are left to --json)."""
    units = d["units"]
    lines = [f"preset {d['preset']}", "", "derived quantities (SI):"]
    for k, v in d.items():
        if k in ("preset", "units", "parameters", "parameter_units", "origins", "calibration", "x", "H",
                 "U0_reference", "flow_rate_conversion",
                 "dH_dV", "shape_pieces", "mode_shapes", "family", "state", "parameter_ranges"):
            continue
        a = np.asarray(v)
        text = np.array2string(a, precision=5, separator=", ") if a.ndim else f"{float(a):.6g}"
        lines.append(f"  {k:>20s}  {text.replace(chr(10), ' ')}  {units.get(k, '')}")
    lines += ["", "parameters:"]
    for k, v in d["parameters"].items():
        val = f"{v:.6g}" if isinstance(v, float) else str(v)
        lines.append(f"  {k:>22s}  {val:>12s} {d['parameter_units'].get(k, ''):<9s} {d['origins'].get(k, '')}")
    if "calibration" in d:
        c = d["calibration"]
        lines += ["", f"calibrated: {c['parameter']} = {c['value']} ({c['meaning']}); target {c['target']}; "
                      f"rerun: {c['command']}"]
    return "\n".join(lines)
