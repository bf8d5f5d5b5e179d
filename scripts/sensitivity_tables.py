"""Generated blocks of docs/sensitivity.md: the preset's elasticities and the Morris screening.

    .venv/bin/python scripts/sensitivity_tables.py [--write]

``sensitivity_elasticities``: the local sensitivities of the default preset's threshold (flow inlet)
and of the cavity inlet, by implicit differentiation (``find_threshold(..., sensitivities="all")``),
as elasticities (theta / y) dy/dtheta of U0_crit, f_crit and P_sub_crit, largest |U0_crit| first,
with the check against central differences of the threshold search itself (tol 1e-10 m/s).
``family_elasticities``: the same for the two-mass family's threshold P_sub,crit at the Ishizaka &
Flanagan (1972) set and an asymmetric convergent set (``solvers/family_sensitivity.py``), checked
against central differences of the family threshold search (one-sided for a01, a02 at the kink).
``sensitivity_cost``: what the local sensitivities of all parameters cost against one threshold, per
inlet and difference (``benchmarks/bench_sensitivity.py``, run here in this process), against the
issue's target of <= 3x, with the share of the time spent assembling the perturbed models.
``sensitivity_screening``: the indices of ``results/sensitivity_S.nc`` (run ``make sensitivity``),
with its sample size, the samples left out and the wall time.  The Markdown goes to stdout; with
``--write`` the blocks are rewritten in docs/*.md (``scripts/update_docs.py`` leaves them to this
script).
"""
import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))

from phonation_sweep.physics.presets import get_preset  # noqa: E402
from phonation_sweep.physics.presets.ishizaka_flanagan1972 import ASYMMETRIC_CONVERGENT as FAMILY_ASYM  # noqa: E402
from phonation_sweep.solvers.threshold import find_threshold  # noqa: E402

PRESET = "sidlof2005"
#: tolerance [Pa] of the family threshold searches whose differences check the sensitivities
FAMILY_FD_TOL = 1e-8
BLOCKS = ("sensitivity_elasticities", "sensitivity_cost", "family_elasticities", "sensitivity_screening")
#: the model family's sets of ``family_elasticities``: the preset, and its asymmetric convergent variant
#: (FAMILY_ASYM, the overrides the preset module defines)
FAMILY_PRESET = "ishizaka_flanagan1972"
#: the parameters the prose names (seed's question: eta, gap, f1, f2 and the shape)
HEADLINE = ("eta", "gap", "f1", "f2", "shape_scale")


def _el(theta, y, dy):
    return theta / y * dy if np.isfinite(dy) and y else np.nan


def _fmt(v, f="{:+.3f}"):
    return "–" if not np.isfinite(v) else f.format(v)


def elasticities() -> str:
    p = get_preset(PRESET)
    flow = find_threshold(p, sensitivities="all")
    cav = find_threshold(p.with_overrides({"inlet": "cavity"}), sensitivities="all")
    sf, sc = flow.extra["sensitivities"], cav.extra["sensitivities"]
    rows, worst = [], 0.0
    for name, e in sorted(sf.items(), key=lambda kv: -abs(kv[1]["elasticity_U0_crit"])):
        th = float(p.get(name))
        ec = sc.get(name, {}).get("elasticity_U0_crit", np.nan)
        check = "–"
        if abs(e["elasticity_U0_crit"]) > 0.01:
            h = 1e-3 * th
            up = find_threshold(p.with_overrides({name: th + h}), tol=1e-10, criticality="none")
            dn = find_threshold(p.with_overrides({name: th - h}), tol=1e-10, criticality="none")
            rel = e["dU0_crit"] / ((up.U0_crit - dn.U0_crit) / (2 * h)) - 1
            worst = max(worst, abs(rel))
            check = f"{rel:+.1e}"
        unit = f" {e['unit']}" if e["unit"] not in ("", "1") else ""
        rows.append(f"| `{name}` | {th:.4g}{unit} | {_fmt(e['elasticity_U0_crit'])} | "
                    f"{_fmt(_el(th, flow.f_crit, e['df_crit']))} | {_fmt(_el(th, flow.P_sub_crit, e['dP_sub_crit']))} | "
                    f"{_fmt(ec)} | {check} |")
    rank = {n: abs(sf[n]["elasticity_U0_crit"]) for n in HEADLINE}
    order = sorted(rank, key=lambda n: -rank[n])
    fr = sorted(HEADLINE, key=lambda n: -abs(_el(float(p.get(n)), flow.f_crit, sf[n]["df_crit"])))
    pr = sorted(HEADLINE, key=lambda n: -abs(_el(float(p.get(n)), flow.P_sub_crit, sf[n]["dP_sub_crit"])))
    head = (f"Default preset `{PRESET}`: U0_crit = {flow.U0_crit:.4f} m/s, f_crit = {flow.f_crit:.1f} Hz, "
            f"P_sub_crit = {flow.P_sub_crit:.1f} Pa (flow inlet); cavity inlet U0_crit = {cav.U0_crit:.4f} m/s.\n"
            f"Of η, gap, f1, f2 and the shape, U0_crit is moved most by {', '.join(f'`{n}`' for n in order)} "
            f"(in that order), f_crit by {', '.join(f'`{n}`' for n in fr[:3])}, P_sub_crit by "
            f"{', '.join(f'`{n}`' for n in pr[:3])}.\n\n"
            "| parameter | value | U0_crit | f_crit | P_sub_crit | U0_crit (cavity) | check (U0_crit) |\n"
            "|---|---|---|---|---|---|---|")
    tail = (f"\nElasticities (θ/y) dy/dθ [-]. *check*: relative difference of dU0_crit/dθ from central differences "
            f"(step 0.1 %) of `find_threshold` at tol 1e-10 m/s, where |elasticity| > 0.01; largest {worst:.1e}. "
            "Parameters absent from a column do not act with that inlet.  Cost: the next table.")
    return "\n".join([head, *rows, tail])


def _family_check(p, name, e, Pc, side):
    """Relative difference of dP_sub_crit/dtheta from differences (step 0.1 %) of the family search
    at tol FAMILY_FD_TOL: central (side 0) or second-order one-sided (+1 / -1)."""
    th = float(p.get(name))
    h = 1e-3 * th

    def P(k):
        q = p.with_overrides({name: th + k * h}) if k else p
        return find_threshold(q, criticality="none", tol=FAMILY_FD_TOL, scan_step=0.01, P_lung_range=(0.8 * Pc, 1.3 * Pc)).P_sub_crit
    fd = (P(1) - P(-1)) / (2 * h) if side == 0 else side * (-3 * P(0) + 4 * P(side) - P(2 * side)) / (2 * h)
    return e["dP_sub_crit"] / fd - 1


def family_elasticities() -> str:
    sets = {"IF72": get_preset(FAMILY_PRESET), "asym": get_preset(FAMILY_PRESET).with_overrides(FAMILY_ASYM)}
    res = {k: find_threshold(p, criticality="none", tol=1e-7, sensitivities="all") for k, p in sets.items()}
    sens = {k: r.extra["sensitivities"] for k, r in res.items()}
    rows, worst = [], 0.0
    for name, e in sorted(sens["asym"].items(), key=lambda kv: -abs(kv[1]["elasticity_P_sub_crit"])):
        cells = []
        for k, p in sets.items():
            if name not in sens[k]:
                cells += ["–", "–", "–"]
                continue
            ek, th = sens[k][name], float(p.get(name))
            check = "–"
            if abs(ek["elasticity_P_sub_crit"]) > 0.01:
                side = {"a01": 1, "a02": -1}.get(name, 0) if k == "IF72" else 0
                rel = _family_check(p, name, ek, res[k].P_sub_crit, side)
                worst = max(worst, abs(rel))
                check = f"{rel:+.1e}"
            cells += [_fmt(ek["elasticity_P_sub_crit"]), _fmt(_el(th, res[k].f_crit, ek["df_crit"])), check]
        p = sets["IF72"]
        unit = f" {e['unit']}" if e["unit"] not in ("", "1") else ""
        rows.append(f"| `{name}` | {float(p.get(name)):.4g}{unit} | " + " | ".join(cells) + " |")
    a0 = sens["IF72"]["a0"]
    r, q = res["IF72"], res["asym"]
    head = (f"Two-mass family, preset `{FAMILY_PRESET}` (a01 = a02: the convergent branch at the kink): "
            f"P_sub_crit = {r.P_sub_crit:.2f} Pa, f_crit = {r.f_crit:.1f} Hz; asymmetric convergent set "
            f"(Q = {FAMILY_ASYM['Q']}, a01 = {FAMILY_ASYM['a01'] * 1e4:.2f} cm^2 > a02): P_sub_crit = {q.P_sub_crit:.2f} Pa, "
            f"f_crit = {q.f_crit:.1f} Hz.  Elasticity of P_sub_crit to the rest area a0 = a01 = a02 at the kink: "
            f"{a0['elasticity_P_sub_crit']:+.6f} (exactly 1: Gamma_th = 2 l d1 P_s / x0).\n\n"
            "| parameter | value (IF72) | P_sub_crit (IF72) | f_crit (IF72) | check (IF72) | P_sub_crit (asym) | "
            "f_crit (asym) | check (asym) |\n|---|---|---|---|---|---|---|---|")
    tail = (f"\nElasticities (θ/y) dy/dθ [-]. *check*: relative difference of dP_sub_crit/dθ from differences "
            f"(step 0.1 %) of the family threshold search at tol {FAMILY_FD_TOL:g} Pa, central except a01 (from above) and a02 "
            f"(from below) at the kink, where |elasticity| > 0.01; largest {worst:.1e}.  Absent (not in the table): "
            "`rho`, `d2`, `collision_factor` (they do not act on the open-glottis linearisation) and `a0` where "
            "a01 != a02.")
    return "\n".join([head, *rows, tail])


def cost() -> str:
    """The ``sensitivity_cost`` block: ``benchmarks/bench_sensitivity.measure()`` as a table."""
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from bench_sensitivity import measure
    m = measure()
    lines = ["| inlet | differences | parameters | one threshold (CPU) | all sensitivities (CPU) | ratio | target <= 3x "
             "| ratio of wall times | model assemblies alone | cold: threshold, sensitivities, ratio | target <= 3x "
             "(cold) | largest difference from central |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in m["rows"]:
        diff = "–" if r["difference"] == "central" else f"{r['max_rel_diff_from_central']:.1%}"
        lines.append(f"| {r['inlet']} | {r['difference']} | {r['n_parameters']} | {r['threshold_s'] * 1e3:.1f} ms "
                     f"| {r['sensitivities_s'] * 1e3:.1f} ms | {r['ratio']:.1f}x | "
                     f"{'met' if r['ratio'] <= 3 else '**not met**'} | {r['ratio_wall']:.1f}x | "
                     f"{r['builds_s'] * 1e3:.1f} ms | {r['threshold_cold_s'] * 1e3:.1f} ms, "
                     f"{r['sensitivities_cold_s'] * 1e3:.1f} ms, {r['ratio_cold']:.1f}x | "
                     f"{'met' if r['ratio_cold'] <= 3 else '**not met**'} | {diff} |")
    lines.append(f"\nBest-of-n times in one process, the threshold's and the sensitivities' runs alternating "
                 f"(`benchmarks/bench_sensitivity.py`: find_threshold with the default Lyapunov criticality, tol "
                 f"1e-4 m/s, against `threshold_sensitivities` at its result), load average {m['load_before']:.1f} "
                 f"before and {m['load_after']:.1f} after on a shared 2-core machine.  The ratio is of CPU times "
                 "(`time.process_time`, the work's cost); the wall times' ratio beside it also counts the waits for a "
                 "core, which on a loaded machine fall more on the longer task.  *Model assemblies alone*: "
                 "`physics.perturbed.perturbed_model` for the perturbed parameter sets (θ ± h) that the sensitivities "
                 "build, with their steady pressures at rest in one compiled call as there, timed on its own (warm).  *Cold*: the channel geometry and structure caches of "
                 "`Model.from_params` emptied before each run, the threshold timed with its own `Model.from_params`: "
                 "the cost at a parameter point not met before (the first columns are warm: the perturbed models' "
                 "geometries and structures cached, as from the second call at a point on).  *Largest difference from central*: of dU0_crit, df_crit, dP_sub_crit "
                 "where |elasticity| > 0.01 (the forward differences' error).")
    return "\n".join(lines)


def screening(path=ROOT / "results" / "sensitivity_S.nc") -> str:
    import xarray as xr
    if not Path(path).exists():
        return f"(run `make sensitivity` to compute `{Path(path).relative_to(ROOT)}`)"
    with xr.open_dataset(path) as ds:
        pars = [str(v) for v in ds.parameter.values]
        lines = [f"{ds.attrs['method'].capitalize()} screening of `studies/sensitivity.toml`: {ds.attrs['samples']} "
                 f"trajectories, {ds.attrs['levels']} levels, {ds.attrs['n_evaluations']} thresholds"
                 + (" (wall time not measured: the samples were reused)" if ds.attrs.get("samples_reused") else
                    f" in {ds.attrs['wall_time_s']:.0f} s wall time on 2 workers (their start-up excluded; load average "
                    f"{ds.attrs['load_average']:.1f})") + ". "
                 f"μ* ± its 95 % bootstrap half-width and σ, in the output's units:\n",
                 "| output | " + " | ".join(f"`{p}`" for p in pars) + " | trajectories used |",
                 "|---|" + "---|" * (len(pars) + 1)]
        for o in ds.output.values:
            u = str(ds.output_units.sel(output=o).values)
            cells = [f"{float(ds.mu_star.sel(output=o, parameter=p)):.3g} ± {float(ds.mu_star_conf.sel(output=o, parameter=p)):.2g} "
                     f"(σ {float(ds.sigma.sel(output=o, parameter=p)):.2g})" for p in pars]
            lines.append(f"| {o} [{u}] | " + " | ".join(cells) + f" | {int(ds.n_groups_used.sel(output=o))} of {ds.attrs['n_groups']} |")
        lines.append(f"\nLeft out: {ds.attrs['excluded_note']}.")
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true", help="rewrite the sensitivity_* blocks of docs/*.md")
    ap.add_argument("--block", choices=BLOCKS, action="append", help="only these blocks (default: all)")
    args = ap.parse_args()
    make = {"sensitivity_elasticities": elasticities, "sensitivity_cost": cost, "family_elasticities": family_elasticities,
            "sensitivity_screening": screening}
    blocks = {name: make[name]() for name in (args.block or BLOCKS)}
    print("\n\n".join(f"<!-- {name} -->\n{text}" for name, text in blocks.items()))
    if args.write:
        from airways_tables import write_blocks     # the one block writer of the scripts
        write_blocks(blocks)


if __name__ == "__main__":
    main()
