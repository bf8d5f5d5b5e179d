"""Regenerate the preset-dependent numbers of README.md and docs/*.md.

Every number that changes with the default preset sits between markers

    <!-- begin:NAME -->
    ...generated text...
    <!-- end:NAME -->

and this script recomputes the text of every block NAME it knows (functions ``block_NAME`` below
and the blocks of ``scripts/reconstruction_table.py``) and rewrites the files atomically.  The
``airways_*`` blocks are left to ``scripts/airways_tables.py --write`` (they take minutes).  A marker
the script does not know is an error; so is a block that no file has.  Run it after changing a
preset (it takes a minute or two; it runs the threshold finder and a few dozen short simulations):

    .venv/bin/python scripts/update_docs.py            # rewrite README.md and docs/*.md
    .venv/bin/python scripts/update_docs.py --check    # exit 1 if a file would change
"""
from __future__ import annotations

import argparse
import math
import re
import sys
from functools import lru_cache
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
sys.path.insert(0, str(ROOT / "benchmarks"))

from phonation_sweep.physics.contact import contact_constants, hertz_constant  # noqa: E402
from phonation_sweep.analysis.measures import vibration_measures  # noqa: E402
from phonation_sweep.physics.model import Model  # noqa: E402
from phonation_sweep.io.output import atomic_path  # noqa: E402
from phonation_sweep.physics.presets import get_preset, preset_calibration  # noqa: E402
from phonation_sweep.solvers.simulate import simulate  # noqa: E402
from phonation_sweep.solvers.threshold import find_threshold, linearise  # noqa: E402

PRESET = "sidlof2005"
FORMER = "sidlof2005_fscale"
#: a block may be indented (inside a list item); its end marker gets the begin marker's indentation
MARKER = re.compile(r"(?P<indent>[ \t]*)<!-- begin:(?P<name>[A-Za-z0-9_]+) -->\n(?P<body>.*?)\n?[ \t]*"
                    r"<!-- end:(?P=name) -->", re.S)


def _log(msg):
    print(f"  {msg}", file=sys.stderr, flush=True)


# --- shared computations (cached) ----------------------------------------------------------------
@lru_cache(None)
def params():
    return get_preset(PRESET)


@lru_cache(None)
def model():
    return Model.from_params(params())


@lru_cache(None)
def threshold(name=PRESET):
    return find_threshold(get_preset(name))


@lru_cache(None)
def run28(name=PRESET):
    _log(f"{name}: 2.8 m/s run")
    return vibration_measures(simulate(get_preset(name), 2.8, 0.3))


@lru_cache(None)
def eta_curve():
    """U0_crit(eta) over the seed's range 1.1-5 at the preset's other values."""
    etas = np.round(np.arange(1.1, 5.0001, 0.1), 4)
    u = [find_threshold(params().with_overrides({"eta": float(e)}), criticality="none").U0_crit for e in etas]
    return etas, np.array(u)


def other_reference():
    """The U0_reference the preset does not take."""
    return "inlet" if params().fluid.U0_reference == "body_start" else "body_start"


@lru_cache(None)
def eta_curve_inlet():
    """U0_crit(eta) with the other U0_reference (``inlet`` for a ``body_start`` preset)."""
    etas = np.round(np.arange(1.1, 5.0001, 0.1), 4)
    p = params().with_overrides({"U0_reference": other_reference()})
    u = [find_threshold(p.with_overrides({"eta": float(e)}), criticality="none").U0_crit for e in etas]
    return etas, np.array(u)


def other_root():
    """The upper root of U0_crit(eta) = 2.25 m/s, computed (not read from CALIBRATION)."""
    from reconstruction_table import other_root as _other
    return _other()


def _threshold_fine(name=PRESET):
    from reconstruction_table import grid_convergence
    return grid_convergence(name)


#: prose of the reconstructed choices, by the value the preset takes
SHAPE_TEXT = {
    "keep_curvature": "printed curvature kept, joint moved so the shape is C¹ with its peak at H0 − g = {peak} mm",
    "c1_refit": "joint kept at 7.1 mm, second parabola refitted so the shape is C¹ with its peak at H0 − g = {peak} mm",
    "shifted_constant": "printed A2 and B2, C2 lowered so the peak is H0 − g = {peak} mm; a {step} mm step at the joint",
}
U0_TEXT = {
    "body_start": "the rest velocity at x = 0, the body's leading edge (eq. 7): flow rate U0 · (H0 − a(0)) = U0 · {QF} mm",
    "inlet": "the velocity at the inlet, where H = H0 (eq. 6): flow rate U0 · H0 = U0 · {QF} mm",
}
U0_ALT = {"body_start": "`inlet` = U0·H0", "inlet": "`body_start` = U0·(H0 − a(0))"}
U0_READING = {
    "body_start": "with eq. (7) read literally (U0 the rest velocity at the body's leading edge; eq. (6)'s loss "
                  "then uses the continuity-consistent flow rate U0·(H0 − a(0)) instead of its printed U0·H0)",
    "inlet": "with eq. (6) read literally (U0 the velocity at the inlet, flow rate U0·H0)",
}
CONTACT_TEXT = {
    "hertz_sphere": "F_H = kH δ^3/2 with the seed's kH = {kH:g} (from E, μ and the preset's curvature: {kH_mat:.1f}); "
                    "`contact_law=hertz_cylinder` is the line contact over the depth h (a heuristic closure)",
    "hertz_cylinder": "line contact over the depth h, F_H = (π/4) E* h δ (a heuristic closure), with the E* of "
                      "kH = {kH:g} (from E, μ and the preset's curvature: {kH_mat:.1f}); `hertz_sphere` is the seed's eq. (10)",
}


def _f(v, spec):
    return "–" if not (isinstance(v, (int, float)) and math.isfinite(v)) else format(v, spec)


# --- README --------------------------------------------------------------------------------------
def validity_sentence(v) -> str:
    """"This run is out of validity: 5 of 7 checks fail (`mach` 2.4 > 0.3, ...)" or that it is valid."""
    failed = {k: c for k, c in v["checks"].items() if not c["ok"]}
    if not failed:
        return f"This run passes all {len(v['checks'])} validity checks (docs/measures.md, \"Validity\")."
    each = ", ".join(f"`{k}` {c['value']:.4g} > {c['limit']:g}" for k, c in failed.items())
    return (f"This run is **out of validity**: {len(failed)} of {len(v['checks'])} validity checks fail ({each}; "
            "docs/measures.md, \"Validity\"), so its numbers are kept but not counted `ok`.")


def block_readme_summary():
    t, m, tf, mf = threshold(), run28(), threshold(FORMER), run28(FORMER)
    cal = preset_calibration(PRESET)
    return (f"With the preset `{PRESET}` the threshold is U0,crit = {t.U0_crit:.4f} m/s ({t.kind}, f_crit = "
            f"{t.f_crit:.1f} Hz) — this value is the **calibration target** (η = {cal['value']:.4f} is the one "
            f"calibrated parameter, see below) — and at U0 = 2.8 m/s the fold settles into "
            f"{'regular ' if m['regular'] else ''}oscillation with {m['impacts_per_period']:.0f} impact{'s' if m['impacts_per_period'] != 1 else ''} per "
            f"period at F0 = {m['F0']:.1f} Hz (a prediction; the seed's physical replica vibrated at 170 Hz).  "
            f"{validity_sentence(m['validity'])}  "
            f"The former default, kept as `{FORMER}`, has f_crit = {tf.f_crit:.1f} Hz and F0 = {mf['F0']:.1f} Hz "
            f"at 2.8 m/s (docs/reconstruction.md compares them).")


def block_readme_preset_table():
    p, geo = params(), model().geometry
    s = geo.shape
    (_, xj, A1, B1, C1), (_, _, A2, B2, C2) = s.pieces
    step = (A2 * xj**2 + B2 * xj + C2) - (A1 * xj**2 + B1 * xj + C1)
    cal = preset_calibration(PRESET)
    kp3 = find_threshold(p.with_overrides({"poiseuille_coefficient": 3.0}), criticality="none").U0_crit
    kH_mat = hertz_constant(p.contact.E, p.contact.poisson, s.peak_radius())
    rows = [
        "| quantity | value | origin |",
        "|---|---|---|",
        f"| a(x) | {A1:g}x² + {B1:g}x + {C1:g} on [0, {xj * 1e3:.4f} mm]; {A2:g}x² + {B2:.4f}x {C2:+.6f} to L "
        f"({SHAPE_TEXT[p.geometry.shape].format(peak=f'{(geo.H0 - p.geometry.gap) * 1e3:.2f}', step=f'{abs(step) * 1e3:.2f}')}) "
        f"| reconstructed (`shape={p.geometry.shape}`; "
        f"{' and '.join(f'`{o}`' for o in SHAPE_TEXT if o != p.geometry.shape)} are the alternatives) |",
        f"| H0 | max a + gap ({geo.H0 * 1e3:.2f} mm at g = {p.geometry.gap * 1e3:.2f} mm) | seed |",
        f"| U0 | {U0_TEXT[p.fluid.U0_reference].format(QF=f'{model().flow_factor * 1e3:.3f}')} "
        f"| reconstructed (`U0_reference={p.fluid.U0_reference}`; {U0_ALT[p.fluid.U0_reference]}) |",
        "| extensions | cubic Hermite splines, flat at the wall, C¹ to the moving body | reconstructed |",
        f"| tissue density | {p.structure.rho_tissue:g} kg/m³ | reconstructed |",
        "| springs | k1 at L1 − l, k2 at L1 + l, tuned to f1, f2 (root with k1 ≥ k2) | reconstructed |",
        f"| f1, f2 | {p.structure.f1:g} Hz, {p.structure.f2:g} Hz | reconstructed |",
        (f"| η | {p.fluid.eta:.4f} (seed range 1.1–5) | **calibrated** ({cal['target']}) |"
         if cal and cal["parameter"] == "eta" else f"| η | {p.fluid.eta:g} (seed range 1.1–5) | reconstructed |"),
        f"| viscous term | Poiseuille loss k_P νu/H² with k_P = {p.fluid.poiseuille_coefficient:g} as printed in eq. (6) "
        f"(steady state = eq. 6); since H is the half-height, Poiseuille flow in the full channel would be k_P = 3 "
        f"(`poiseuille_coefficient=3`: U0,crit {kp3:.2f} m/s before recalibration); `viscous=laplacian` gives eq. 4 "
        "as printed | seed / reconstructed |",
        f"| contact | {CONTACT_TEXT[p.contact.contact_law].format(kH=p.contact.kH, kH_mat=kH_mat)} "
        f"| {'seed' if p.contact.contact_law == 'hertz_sphere' else 'reconstructed'} |",
        f"| closure | the flow stops when g < g_closure = {p.numerics.g_closure * 1e3:g} mm; contact (Hertz) when g < 0 "
        "| reconstructed |",
    ]
    return "\n".join(rows)


def block_readme_calibration():
    cal, calf = preset_calibration(PRESET), preset_calibration(FORMER)
    p = params()
    e, u = eta_curve()
    ei, ui = eta_curve_inlet()
    k = int(np.nanargmax(u))
    ki = int(np.nanargmax(ui))
    t = find_threshold(p, criticality="none")
    g = _threshold_fine()
    from reconstruction_table import root_comparison
    roots = root_comparison()
    other_ref = other_reference()
    return (f"**Calibration.** Exactly one quantity is fitted: the flow-separation constant η, which the seed "
            f"gives only as the range 1.1–5, solved by Brent's method so that U0,crit = {cal['target_U0_crit']:g} m/s "
            f"(`phonation-sweep calibrate`, stored in `phonation_sweep/physics/presets/{PRESET}.py`): η = {cal['value']:.4f} "
            f"(recomputed: U0,crit = {t.U0_crit:.5f} m/s, f_crit = {t.f_crit:.1f} Hz).  "
            f"Why this one: {U0_READING[p.fluid.U0_reference]}, `shape = {p.geometry.shape}` and the "
            f"reconstructed (f1, f2) = ({p.structure.f1:g}, {p.structure.f2:g}) Hz (plausible values, not taken "
            f"from a publication), U0,crit(η) rises to {u[k]:.2f} m/s near η = {e[k]:.1f} and "
            f"falls again, so the target lies inside the seed's range; it is crossed twice (η = {cal['value']:.3f} and "
            f"{other_root():.3f}).  The lower root is taken: U0,crit is better conditioned there "
            f"(dU0,crit/dη = {roots['lower']['slope']:+.2f} against {roots['upper']['slope']:+.2f} m/s), while the "
            f"upper root's F0 at 2.8 m/s ({roots['upper']['F0']:.1f} Hz) is nearer the replica's 170 Hz "
            "(docs/reconstruction.md weighs both).  "
            f"With `U0_reference = {other_ref}` instead, U0,crit(η) peaks "
            f"at {ui[ki]:.2f} m/s" + (", and a second fitted quantity would be needed" if ui[ki] < cal['target_U0_crit'] else "")
            + f" (the former default `{FORMER}` fits {calf['parameter']} = {calf['value']:.3f} instead).  "
            f"The fit belongs to the default grid (n_body = {g['n_body'][0]}): the grid-converged U0,crit at this η "
            f"is {g['extrapolated']:.4f} m/s (Richardson from n_body = {', '.join(map(str, g['n_body']))}).  "
            "The tests then check predictions the fit did not touch: "
            "eigenvalue growth rate and frequency against the nonlinear solver at 0.97 and 1.03 U0,crit, regular "
            "impacts at 2.8 m/s, energy conservation in vacuo, the steady flow against eq. (6), and convergence.")


@lru_cache(None)
def closure_rows():
    """(g_closure, the run's status, F0, peak stress, max gap, state) of the closure runs,
    measured as ``phonation-sweep measures`` does (``convergence_table.run_measures``)."""
    from convergence_table import run_measures
    rows = []
    for gc in (0.04e-3, 0.03e-3, 0.02e-3, 0.015e-3, 0.01e-3, 0.005e-3, 0.0025e-3):
        _log(f"g_closure = {gc * 1e3:g} mm")
        ds = simulate(params().with_overrides({"g_closure": gc}), 2.8, 0.3)
        state, F0, s, gmax = run_measures(ds)
        rows.append((gc, ds.attrs["status"], F0, s, gmax, state))
    return rows


def block_readme_closure():
    ok = [r for r in closure_rows() if r[1] == "ok" and math.isfinite(r[2])]   # settled runs
    (ga, _, a, *_), (gb, _, b, *_) = ok[0], ok[-1]
    gc = params().numerics.g_closure
    return (f"* **Closure.** The seed prescribes the inlet flow rate, so the pressure near closure grows like\n"
            f"  1/g²; the flow stops below `g_closure` ({gc * 1e3:g} mm).  Results at fixed `g_closure` converge in time\n"
            f"  step and grid, but F0 and the impact stress keep changing as `g_closure` → 0 ({a:.0f} → {b:.0f} Hz for\n"
            f"  {ga * 1e3:g} → {gb * 1e3:g} mm; `docs/verification.md`).  The linear threshold does not depend on it.  This flow\n"
            "  inlet is the singular limit V_sub → 0 of a subglottal cavity; the airway inlets (`--set inlet=cavity`\n"
            "  with `V_sub`, or `--set inlet=pressure` with `--P-lung`, and a supraglottal `R_supra`, `L_supra`)\n"
            "  make the inlet flow a state, and their closure converges: in time step and in the closing gap\n"
            "  `g_min` → 0, because the viscous loss carries the slip correction of rarefied air near closure\n"
            "  (`mean_free_path`; without it the squeeze film between the closing folds has no limit,\n"
            "  `docs/airways.md`).")


# --- docs/reconstruction.md --------------------------------------------------------------------
def block_preset_choice():
    cal = preset_calibration(PRESET)
    e, u = eta_curve()
    ei, ui = eta_curve_inlet()
    k, ki = int(np.nanargmax(u)), int(np.nanargmax(ui))
    p = params()
    show = (1.1, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0)
    curve = ", ".join(f"{ee:g}: {uu:.3f}" for ee, uu in zip(e, u) if any(abs(ee - v) < 1e-9 for v in show))
    return (f"With `U0_reference = {p.fluid.U0_reference}`, `shape = {p.geometry.shape}` and (f1, f2) = "
            f"({p.structure.f1:g}, {p.structure.f2:g}) Hz, U0,crit(η) over the seed's range is (η: m/s) {curve}.  "
            f"Its maximum, {u[k]:.3f} m/s at η ≈ {e[k]:.1f}, lies above the seed's 2.25 m/s, so η alone reaches the "
            f"target, twice: at η = {cal['value']:.4f} and η = {other_root():.4f}.  With `U0_reference = {other_reference()}` "
            f"the maximum is {ui[ki]:.3f} m/s (at η ≈ {ei[ki]:.1f})"
            + (": no η in the range reaches 2.25 m/s, and a second fitted quantity (the former frequency scale) "
               "would be needed." if ui[ki] < cal["target_U0_crit"] else "."))


# --- docs/verification.md ------------------------------------------------------------------------
def block_steady_flow_error():
    from phonation_sweep.physics.flow import steady_pressure_eq6
    p = params().with_overrides({"eta": 1.1})
    m = Model.from_params(p)
    got = m.loads(np.zeros(4), 2.25, frozen=True)["p"]
    ref = steady_pressure_eq6(m.geometry, p.fluid, 2.25)
    err = np.max(np.abs(got - ref)) / np.max(np.abs(ref))
    return ("With the wall held still, the kernel's pressure equals the steady Bernoulli–Poiseuille solution of\n"
            f"eq. (6), evaluated independently with adaptive quadrature: max relative error {err:.1e} at the default\n"
            "grid (η = 1.1, U0 = 2.25 m/s), decreasing under refinement (`tests/test_flow.py`).  Without viscosity\n"
            "the subglottal pressure is exactly ½ρ(Q²/(ηg)² − U_in²), Q = U0 · `Model.flow_factor`, U_in = Q/H0.")


@lru_cache(None)
def convergence_rows():
    from convergence_table import measures as conv_measures
    rows = []
    for dt, nb in ((4e-5, 32), (2e-5, 64), (1e-5, 128), (5e-6, 256)):
        _log(f"dt = {dt:g}, n_body = {nb}")
        q = params().with_overrides({"dt": dt, "n_body": nb, "rtol": 0.0})     # fixed RK4 steps of dt
        F0, s, gmax = conv_measures(simulate(q, 2.8, 0.3))
        u = find_threshold(q, criticality="none", tol=1e-6).U0_crit
        rows.append((dt, nb, F0, s, gmax, u))
    return rows


def block_convergence_table():
    lines = ["| dt [s] | n_body | F0 [Hz] | peak impact stress [Pa] | max gap [mm] | U0_crit [m/s] |",
             "|---|---|---|---|---|---|"]
    for dt, nb, F0, s, gmax, u in convergence_rows():
        d = " (default)" if nb == 64 else ""
        lines.append(f"| {dt:g}{d} | {nb}{d} | {F0:.3f} | {s:.1f} | {gmax * 1e3:.4f} | {u:.5f} |")
    r = convergence_rows()
    dF = abs(r[2][2] / r[1][2] - 1) * 100
    ds = abs(r[2][3] / r[1][3] - 1) * 100
    du = [abs(r[i + 1][5] - r[i][5]) for i in range(3)]
    lines += ["", f"Halving both dt and the grid spacing from the default changes F0 by {dF:.3f} % and the peak impact",
              f"stress by {ds:.3f} % (test: < 1 %).  U0,crit changes by {du[0]:.2e}, {du[1]:.2e}, {du[2]:.2e} m/s "
              "under successive halvings."]
    return "\n".join(lines)


def block_closure_table():
    lines = ["| g_closure [mm] | state | F0 [Hz] | peak impact stress [Pa] | max gap [mm] |", "|---|---|---|---|---|"]
    for gc, status, F0, s, gmax, state in closure_rows():
        d = " (default)" if gc == params().numerics.g_closure else ""
        if status == "ok" and math.isfinite(F0):
            lines.append(f"| {gc * 1e3:g}{d} | {state} | {F0:.3f} | {s:.1f} | {gmax * 1e3:.4f} |")
        else:
            lines.append(f"| {gc * 1e3:g}{d} | {state} | – | – | – |")
    return "\n".join(lines + [
        "", "The measures are those of `phonation-sweep measures` (`vibration_measures`): state of the run, "
        "F0 the cycle\nrate and the peak impact stress the per-cycle peak, both averaged over the settled cycles; "
        "max gap the\nlargest gap over those cycles (`scripts/convergence_table.py`, `run_measures`)."])


def block_closure_text():
    ok = [r for r in closure_rows() if r[1] == "ok" and math.isfinite(r[2])]
    dF = [ok[i][2] - ok[i + 1][2] for i in range(len(ok) - 1)]
    bad = [r[0] for r in closure_rows() if r[1] != "ok"]
    unsettled = [r[0] for r in closure_rows() if r[1] == "ok" and not math.isfinite(r[2])]
    ratio = (ok[-1][3] / ok[0][3]) ** (1 / max(len(ok) - 1, 1))
    tail = (f"; at {', '.join(f'{g * 1e3:g}' for g in bad)} mm the pressure spike at reopening throws the fold out "
            "of the\nchannel and the solver reports `blew_up`") if bad else ""
    if unsettled:
        tail += (f"; at {', '.join(f'{g * 1e3:g}' for g in unsettled)} mm the run has not settled within "
                 "its 0.3 s (state `unsettled`, no F0)")
    return (f"F0 changes by {min(dF):.1f} to {max(dF):.1f} Hz from one g_closure to the next and the impact stress by a "
            f"factor of about {ratio:.2f} per step, with\nno sign of a limit{tail}.  This is a property of the "
            "flow-rate boundary condition,\nnot of the discretisation (the dt/grid table above is converged at the "
            "default g_closure): the limit\ng_closure → 0 does not exist for this model.  The threshold (linear, open "
            "glottis) does not depend\non it.  This flow inlet is the singular limit V_sub → 0 of the subglottal cavity; with the "
            "airway inlets\nbelow the flow stops by itself before contact and only the small gap g_min "
            "remains (what converges\nas g_min → 0 and what does not is measured in `docs/airways.md`).")


def block_contact_modulus():
    p, r = params(), model().geometry.shape.peak_radius()
    kH, E_star = contact_constants(p.contact, r)
    return (f"Peak impact stresses are the Hertz stresses of the effective modulus implied by kH = {kH:g} N m^-3/2\n"
            f"(E* = 3 kH / (4 sqrt r) = {E_star / 1e3:.2f} kPa for the radius r = {r * 1e3:.4f} mm of the `{p.geometry.shape}` "
            f"shape; E/(1 − μ²) = {p.contact.E / (1 - p.contact.poisson ** 2) / 1e3:.2f} kPa), so force and stress follow "
            "one contact law.")


@lru_cache(None)
def growth():
    from reconstruction_table import growth_check
    return growth_check(model(), threshold().U0_crit)


def block_growth_check():
    g0, g1 = growth()
    lam0 = linearise(model(), 0.97 * threshold().U0_crit).eigenvalues[0]
    return (f"Started at the static equilibrium with a 1e-7 m lift perturbation, the nonlinear solver's small\n"
            f"oscillation at 0.97·U0,crit decays at σ = {g0['sigma']:.3f} 1/s with f = {g0['f']:.3f} Hz; the leading "
            f"eigenvalue is\n{lam0.real:.3f} ± {abs(lam0.imag):.3f}i ({g0['lam_f']:.3f} Hz).  At 1.03·U0,crit it grows at "
            f"{g1['sigma']:.3f} 1/s, {g1['f']:.3f} Hz against the\neigenvalue's {g1['lam_re']:.3f} 1/s, {g1['lam_f']:.3f} Hz "
            "(fit window 0.04–0.16 s, before the amplitude saturates).  The\nissue asks for 10 %; the tests hold them to "
            "2 % (growth) and 0.5 % (frequency), and the w1–w2 phase\nlag and amplitude ratio of the small oscillation "
            "to 2° and 2 % of the critical mode\n(`tests/test_threshold.py`).")


def block_rest_vs_equilibrium():
    from scipy.optimize import brentq
    t = threshold()
    U_rest = brentq(lambda U: linearise(model(), U, about="rest").eigenvalues[0].real, 0.5, t.U0_crit, xtol=1e-5)
    return (f"Linearising about the undeformed position instead of the static equilibrium gives U0,crit = {U_rest:.4f} m/s,\n"
            f"{100 * (1 - U_rest / t.U0_crit):.1f} % lower than the {t.U0_crit:.4f} m/s about the equilibrium (the mean "
            f"pressure rotates the fold by\n{t.V_eq[0]:.4f} rad and opens it by {-t.V_eq[1] * 1e6:.0f} µm at threshold).  "
            "The library reports the equilibrium value; `linearise(..., about=\"rest\")`\ngives the other.")


def block_reference_threshold():
    from numpy_reference import numpy_threshold
    u_np = numpy_threshold(model())
    u = find_threshold(model(), criticality="none").U0_crit
    return ("`benchmarks/numpy_reference.py` implements the same open-glottis step in plain NumPy/SciPy\n"
            "(cumulative trapezoid, grid-based separation point, fsolve); its accelerations agree with the compiled\n"
            f"kernel to 0.2 % and its threshold is {u_np:.5f} m/s against {u:.5f} m/s (`tests/test_reference.py` checks both).")


def _energy_mismatch(dt, **over):
    """(max |energy balance| [J], dissipated [J], impacts) over 0.08 s at 2.8 m/s
    (``integrator_table.energy_mismatch``): fixed RK4 steps of dt unless ``over`` sets rtol."""
    from integrator_table import energy_mismatch

    return energy_mismatch(**{"dt": dt, "rtol": 0.0, **over})


def block_energy_balance():
    _log("energy balance at four time steps")
    res = [_energy_mismatch(dt) for dt in (2e-5, 1e-5, 5e-6, 2.5e-6)]
    rtol = params().numerics.rtol
    ad = [_energy_mismatch(2e-5, rtol=r) for r in (rtol, rtol / 10, rtol / 100)]
    return ("The fixed-step solver (rtol = 0) integrates the aerodynamic work and the damping loss with the RK4 "
            "weights through every\n"
            "event (`work_aero`, `work_damping` in the run Dataset).  Kinetic + spring + Hertz energy\n"
            "(2/5 kH δ^5/2) changes by exactly their difference: over 0.08 s at 2.8 m/s "
            f"({res[0][2]} impacts) the mismatch\nis {res[0][0]:.1e} J against {res[0][1]:.1e} J dissipated, and it "
            "falls at fourth order with dt\n(" + ", ".join(f"{r[0]:.1e}" for r in res) +
            " J for dt = 20, 10, 5, 2.5 µs) (`tests/test_simulate.py`).  The error-controlled default integrates them "
            f"as quadrature\ncomponents of its Dormand-Prince steps: the mismatch is {ad[0][0]:.1e} J at rtol = {rtol:g} "
            f"and falls with the tolerance\n({', '.join(f'{r[0]:.1e}' for r in ad)} J at rtol = {rtol:g}, "
            f"{rtol / 10:g}, {rtol / 100:g}).")


def block_near_closure_substeps():
    """The flow inlet's sub-steps near closure: what happens without them (default preset)."""
    _log("near_closure_substeps on and off")
    n_sub = params().numerics.near_closure_substeps
    e_on, d_on, _ = _energy_mismatch(2e-5)
    e_off, d_off, _ = _energy_mismatch(2e-5, near_closure_substeps=1)
    fixed = params().with_overrides({"rtol": 0.0})
    f_on = vibration_measures(simulate(fixed, 2.8, 0.3))["F0"]
    f_off = vibration_measures(simulate(fixed.with_overrides({"near_closure_substeps": 1}), 2.8, 0.3))["F0"]
    st = {n: simulate(fixed.with_overrides({"g_closure": 1e-5, "near_closure_substeps": n}), 2.8, 0.3).attrs["status"]
          for n in (1, n_sub)}
    gc = f"g_closure = 0.01 mm {'blows up' if st[1] == 'blew_up' else f'ends with status `{st[1]}`'} without them"
    gc += f" (`{st[n_sub]}` with them)" if st[n_sub] != st[1] else f", as with them"
    return (f"Near closure the flow force grows like 1/g², so while the glottis is open with g < 4 g_closure the\n"
            f"fixed-step solver (rtol = 0; the error-controlled default shortens its steps there by itself) takes `near_closure_substeps` = {n_sub} sub-steps per step.  Without them (`near_closure_substeps` = 1;\n"
            f"default preset, 2.8 m/s, dt = 20 µs) the energy balance (below) is off by {100 * e_off / d_off:.2g} % of the\n"
            f"dissipated energy over 0.08 s against {100 * e_on / d_on:.1g} % with them, F0 is {f_off:.2f} Hz instead of "
            f"{f_on:.2f} Hz,\nand {gc}.")


@lru_cache(None)
def acoustic():
    _log("SPL and MFDR at three time steps and three bandwidths")
    raw, bl = [], []
    for dt in (2e-5, 1e-5, 5e-6):
        ds = simulate(params().with_overrides({"dt": dt}), 2.8, 0.2)
        raw.append(vibration_measures(ds, bandwidth=None)["SPL"])
        m = vibration_measures(ds)
        bl.append((m["SPL"], m["MFDR"]))
        if dt == 2e-5:
            bw = [vibration_measures(ds, bandwidth=b) for b in (2500.0, 5000.0, 10000.0)]
    return raw, bl, [(m["MFDR"], m["SPL"]) for m in bw]


def block_acoustic_verification():
    raw, bl, bw = acoustic()
    return ("SPL and MFDR are computed from the flow band-limited to 5 kHz, because the abrupt stop of the flow\n"
            f"at closure makes the raw dQ/dt a step/dt spike (raw SPL {raw[0]:.1f}, {raw[1]:.1f}, {raw[2]:.1f} dB at "
            f"dt = 20, 10, 5 µs).\nBand-limited: SPL {bl[0][0]:.2f}, {bl[1][0]:.2f}, {bl[2][0]:.2f} dB; MFDR "
            f"{bl[0][1]:.2f}, {bl[1][1]:.2f}, {bl[2][1]:.2f} m³/s² (docs/measures.md).\nThey converge in dt at a fixed "
            "bandwidth, but their absolute values are set by the bandwidth\n"
            f"(MFDR {bw[0][0]:.2f}, {bw[1][0]:.2f}, {bw[2][0]:.2f} m³/s² and SPL {bw[0][1]:.1f}, {bw[1][1]:.1f}, "
            f"{bw[2][1]:.1f} dB for 2.5, 5, 10 kHz), because the\nfiltered closure step dominates them: compare them "
            "between runs at one bandwidth only.")


def block_acoustic_measures():
    raw, bl, bw = acoustic()
    return ("**Flow at closure.** With a prescribed inlet velocity the model stops the flow abruptly when the\n"
            "gap falls below `g_closure`, and restarts it from the steady solution (eq. 6) on opening. Both\n"
            "are steps in Q(t), so a plain max of −dQ/dt would be a spike of size step/dt, and the raw SPL\n"
            f"grows by about {(raw[2] - raw[0]) / 2:.1f} dB per halving of the time step ({raw[0]:.1f}, {raw[1]:.1f}, "
            f"{raw[2]:.1f} dB at dt = 20, 10, 5 µs).\n"
            "`MFDR`, `SPL`, the WAV file and the spectrogram therefore use the flow band-limited to\n"
            "`bandwidth` = 5 kHz (Gaussian smoothing, zero phase, no overshoot, −3 dB at 5 kHz;\n"
            f"`sound.band_limited_flow`).  They then converge in the time step: SPL {bl[0][0]:.2f}, {bl[1][0]:.2f}, "
            f"{bl[2][0]:.2f} dB and\nMFDR {bl[0][1]:.2f}, {bl[1][1]:.2f}, {bl[2][1]:.2f} m³/s² at dt = 20, 10, 5 µs.  "
            "Their absolute values, however, are set by the\nbandwidth, since the filtered closure step dominates them "
            f"(MFDR {bw[0][0]:.2f}, {bw[1][0]:.2f}, {bw[2][0]:.2f} m³/s², SPL {bw[0][1]:.1f},\n{bw[1][1]:.1f}, "
            f"{bw[2][1]:.1f} dB at 2.5, 5, 10 kHz): compare them between runs at the same bandwidth only.  The band "
            "limit needs samples at ≥ 20 kHz (`output_every` ≤ 2 at\nthe default step); coarser runs give NaN for "
            "these two measures.  `bandwidth=None` gives the raw\nvalues; the size of the step is reported as "
            "`closure_flow_step`.")


def block_seed_run_measures():
    ds = simulate(params(), 2.8, 0.2)
    m = vibration_measures(ds)
    return ("The functions take keyword options `n_settle`, `rtol`, `max_multiplicity`, `min_amplitude` [m],\n"
            "`hysteresis` [-], `open_threshold` [m], `distance` [m] and `bandwidth` [Hz]; `phonation-sweep measures` "
            "exposes `--n-settle` and\n"
            f"`--rtol`. For the U0 = 2.8 m/s run of the default preset (0.2 s) the measures give F0 ≈ {m['F0']:.0f} Hz,\n"
            f"{m['impacts_per_period']:.0f} impact{'s' if m['impacts_per_period'] != 1 else ''} per period, open quotient ≈ {m['open_quotient']:.2f}, a transient "
            f"of ≈ {m['transient_length'] * 1e3:.0f} ms and peak impact stress\n≈ {m['peak_impact_stress'] / 1e3:.1f} kPa "
            f"(δ/r ≈ {m['peak_penetration_over_radius']:.2f}), SPL ≈ {m['SPL']:.1f} dB at 0.2 m (the seed reports "
            "F0 ≈ 170 Hz for its physical replica and a short transient).")


# -------------------------------------------------------------------------------------------------
def all_blocks() -> dict:
    import reconstruction_table
    gens = {name[len("block_"):]: fn for name, fn in globals().items() if name.startswith("block_")}
    gens["reconstruction_table"] = reconstruction_table.table
    gens["predictions"] = reconstruction_table.predictions_table
    gens.update(reconstruction_table.PROSE_BLOCKS)
    return gens


def blocks_of_other_scripts() -> tuple[str, ...]:
    """The blocks other generators write (each by its own ``--write``, minutes each): left alone here."""
    from airways_tables import BLOCKS as airway_blocks
    from integrator_table import BLOCKS as integrator_blocks
    from sensitivity_tables import BLOCKS as sensitivity_blocks
    from trust_tables import BLOCKS as trust_blocks

    return (*airway_blocks,                             # scripts/airways_tables.py --write
            "bifurcation_cavity", "bifurcation_flow",    # scripts/bifurcation_report.py --write
            "bifurcation_speed", "bifurcation_study",    # scripts/bifurcation_report.py speed|study --write
            *trust_blocks, *sensitivity_blocks,          # scripts/trust_tables.py, sensitivity_tables.py --write
            "timings",                                   # scripts/timings.py --write (make run, cold and warm)
            "large_store", "client_memory",              # benchmarks/bench_large_store.py, bench_client_memory.py --write
            *integrator_blocks,                          # scripts/integrator_table.py --write
            "performance", "search_cost",                # scripts/performance_report.py --write
            "classic_checks",                            # scripts/classic_checks.py --write (docs/models.md)
            "vrp_validity")                              # scripts/docs_figures.py (make docs-figures)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="only report whether a file would change (exit 1)")
    ap.add_argument("--only", default=None, metavar="NAME[,NAME...]",
                    help="regenerate only these blocks (the others are left as they are)")
    args = ap.parse_args(argv)
    gens = all_blocks()
    other_blocks = blocks_of_other_scripts()
    files = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
    texts = {f: f.read_text() for f in files}
    used = {m["name"] for t in texts.values() for m in MARKER.finditer(t)}
    unknown = used - set(gens) - set(other_blocks)
    if unknown:
        print(f"error: unknown block(s) {', '.join(sorted(unknown))}", file=sys.stderr)
        return 2
    missing = set(gens) - used
    if missing:
        print(f"error: no marker for block(s) {', '.join(sorted(missing))}", file=sys.stderr)
        return 2
    cache: dict[str, str] = {}

    def render(m):
        name = m["name"]
        if name in other_blocks or (args.only and name not in args.only.split(",")):
            return m.group(0)
        if name not in cache:
            _log(f"block {name}")
            cache[name] = gens[name]().rstrip("\n")
        ind = m["indent"]
        return f"{ind}<!-- begin:{name} -->\n{cache[name]}\n{ind}<!-- end:{name} -->"

    changed = []
    for f, t in texts.items():
        new = MARKER.sub(render, t)
        if new != t:
            changed.append(f.relative_to(ROOT))
            if not args.check:
                with atomic_path(f) as tmp:
                    Path(tmp).write_text(new)
    print(("would change: " if args.check else "rewrote: ") + (", ".join(map(str, changed)) or "nothing"))
    return 1 if args.check and changed else 0


if __name__ == "__main__":
    sys.exit(main())
