"""Numbers of docs/bifurcation.md.  First the documented example: the default preset with the
cavity inlet (its branch of periodic orbits, special points, the checks against the Hopf point,
the normal form and a settled run, the smooth fold with its multiplier through +1, the hysteresis
width and the ramp-rate dependence of the down-ramp offset).  Then the second, caveated example:
the flow inlet of ``sidlof2005_fscale`` (corner at the closure gap, period doubling, ramps, the
closure-gap dependence of the fold).  Prints Markdown.
Then ``speed``: the CPU time of a branch with each corrector and of two points of the hysteresis
study fast and careful (``benchmarks/bench_bifurcation.py``), with the targets' verdicts; ``study``:
the wall time of ``make hysteresis``'s 10 x 10 sweep on 2 workers.
Run: .venv/bin/python scripts/bifurcation_report.py [cavity|flow|speed|study ...] [--write]  (several minutes
each; without a name cavity and flow; --write rewrites the blocks bifurcation_cavity /
bifurcation_flow / bifurcation_speed / bifurcation_study of docs/bifurcation.md)."""
import sys
import time
from pathlib import Path

import numpy as np

from phonation_sweep.solvers.continuation import bifurcation_branch, branch_from_hopf, nearest_one
from phonation_sweep.solvers.hysteresis import down_ramp_offset
from phonation_sweep.analysis.measures import vibration_measures
from phonation_sweep.physics.model import Model
from phonation_sweep.solvers.orbits import OrbitProblem, shoot
from phonation_sweep.physics.presets import get_preset
from phonation_sweep.solvers.simulate import simulate
from phonation_sweep.solvers.threshold import find_threshold


def _timed_branch(prob, th):
    """The branch from the Hopf point over U0 in [0.3, 3] m/s and its wall time [s]."""
    t0 = time.perf_counter()
    br = bifurcation_branch(prob, th, 0.3, 3.0)
    return br, time.perf_counter() - t0


def _special_table(br, unit="m/s", mult_fmt=".4g"):
    print(f"| special point | U0 [{unit}] | F0 [Hz] | amplitude [mm] | g_min [mm] | note |")
    print("|---|---|---|---|---|---|")
    for p in br.special:
        note = []
        if p["kind"] == "fold":
            note.append("smooth" if p["smooth"] else "corner (non-smooth fold)")
            note.append("nearest-1 multipliers either side: " +
                        ", ".join(f"{m.real:{mult_fmt}}" for m in p["multipliers_nearest_one"]))
        if p.get("near_corner"):
            note.append("near the corner: unreliable")
        print(f"| {p['kind']} | {p['value']:.4f} | {p['F0']:.2f} | {p['amplitude'] * 1e3:.4f} | "
              f"{p['g_min'] * 1e3:.4f} | {'; '.join(note)} |")


def _start_and_normal_form(br, th, params):
    """The first orbit against the Hopf point, and the square-root law U0 = U0_0 + c A^2 fitted over
    the small orbits (amplitude < 0.1 gap) near it."""
    o = br.orbits[0]
    print(f"\nFirst orbit: U0 = {o.value:.5f} m/s ({(o.value / th.U0_crit - 1) * 100:+.3f} % from U0_crit), "
          f"F0 = {o.F0:.3f} Hz ({(o.F0 / th.f_crit - 1) * 100:+.3f} % from f_crit).\n")
    small = [x for x in br.orbits[:12] if x.measures["amplitude"] < 0.1 * params.geometry.gap]
    A2 = np.array([x.measures["amplitude"] ** 2 for x in small])
    U = np.array([x.value for x in small])
    c, u0 = np.polyfit(A2, U, 1)
    res = np.max(np.abs(u0 + c * A2 - U))
    print(f"Normal form: over the {len(small)} orbits with amplitude < 0.1 gap, U0 = U0_0 + c A^2 with "
          f"U0_0 = {u0:.5f} m/s ({(u0 / th.U0_crit - 1) * 100:+.4f} % from U0_crit), c = {c:.4g} m/s per m^2 "
          f"({'negative: the branch bends back, as l1 > 0 says' if c < 0 else 'positive'}), largest residual "
          f"{res * 1e3:.3g} mm/s of a {np.ptp(U) * 1e3:.3g} mm/s span.\n")


def cavity():
    """The documented example: the default preset with the cavity inlet."""
    params = get_preset("sidlof2005").with_overrides({"inlet": "cavity"})
    model = Model.from_params(params)
    prob = OrbitProblem(model)
    th = find_threshold(model)
    aw = params.airways
    print(f"Preset `{params.name}` with `inlet = cavity` (V_sub = {aw.V_sub * 1e6:g} cm^3, the preset's "
          f"default; closure gap g_min = {aw.g_min * 1e9:g} nm, mean_free_path = {aw.mean_free_path:g} m; state of {model.n_state}): threshold module "
          f"U0_crit = {th.U0_crit:.5f} m/s, f_crit = {th.f_crit:.3f} Hz, first Lyapunov coefficient "
          f"{th.lyapunov:+.3g} ({th.criticality}); gap = {params.geometry.gap * 1e3:g} mm, "
          f"dt = {params.numerics.dt:g} s.\n")
    br, wall = _timed_branch(prob, th)
    print(f"Branch `bifurcation_branch(..., 0.3, 3.0)`: {len(br.orbits)} orbits in {wall:.1f} s wall "
          f"(2 shared cores under load); stopped: {br.message}.\n")
    _special_table(br)
    pd = [p for p in br.special if p["kind"] == "period_doubling"]
    if not pd:
        print(f"\nNo period doubling (no real multiplier through -1) on the branch up to "
              f"{br.orbits[-1].value:.3f} m/s; the largest multiplier modulus of the last orbit is "
              f"{np.max(np.abs(br.orbits[-1].multipliers)):.3f}.")
    _start_and_normal_form(br, th, params)
    fold = [p for p in br.special if p["kind"] == "fold"]
    f = fold[0]
    i = f["index"]
    mu = [nearest_one(br.orbits[k]).real for k in (i, i + 1)]
    Uk = [br.orbits[k].value for k in (i, i + 1)]
    U_mu = Uk[0] + (mu[0] - 1) / (mu[0] - mu[1]) * (Uk[1] - Uk[0])
    print(f"Fold of cycles (U0_offset): U0 = {f['value']:.5f} m/s from the tangent (parabola through three "
          f"orbits), {U_mu:.5f} m/s where the multiplier nearest +1 crosses +1 (linear between the orbits at "
          f"{Uk[0]:.5f} and {Uk[1]:.5f} m/s, multipliers {mu[0]:.4f} and {mu[1]:.4f}); g_min there "
          f"{f['g_min'] * 1e3:.4f} mm > g_min = {aw.g_min * 1e9:g} nm: the fold is smooth and comes before "
          f"the orbit closes or touches.  Hysteresis width U0_crit - U0_offset = {th.U0_crit - f['value']:.4f} m/s "
          f"({(1 - f['value'] / th.U0_crit) * 100:.2f} % of U0_crit).\n")
    print("| orbit | U0 [m/s] | stable | nontrivial multipliers (largest modulus first) |")
    print("|---|---|---|---|")
    for k in range(max(0, i - 2), min(len(br.orbits), i + 4)):
        x = br.orbits[k]
        print(f"| {k} | {x.value:.5f} | {x.stable} | {', '.join(f'{m:.3g}' for m in x.multipliers)} |")
    U28 = 2.8
    near = min(br.orbits, key=lambda x: abs(x.value - U28))
    o = shoot(prob, near.y0, near.period, U28)
    run = simulate(model, U28, 0.6)
    m = vibration_measures(run)
    print(f"\n| at U0 = {U28} m/s | continued orbit | settled run (0.6 s from rest) | difference |")
    print("|---|---|---|---|")
    for lab, a, b in (("F0 [Hz]", o.F0, m["F0"]), ("amplitude [mm]", o.measures["amplitude"] * 1e3,
                                                   m["amplitude"] * 1e3),
                      ("peak impact stress [Pa]", o.measures["peak_stress"], m["peak_impact_stress"])):
        print(f"| {lab} | {a:.5g} | {b:.5g} | {(a / b - 1) * 100:+.3f} % |")
    print(f"\nFloquet multipliers at {U28} m/s: {', '.join(f'{x:.3g}' for x in o.multipliers)} "
          f"(trivial {o.trivial_multiplier.real:.4f}); stable: {o.stable}.\n")
    U_hi, U_lo = 1.5, 1.3
    near = min((x for x in br.orbits[i + 1:]), key=lambda x: abs(x.value - U_hi))
    o = shoot(prob, near.y0, near.period, U_hi)
    print(f"Down ramps of U0 from the stable orbit at {U_hi} m/s (multiplier modulus "
          f"{np.max(np.abs(o.multipliers)):.3f}) to {U_lo} m/s; offset = last U0 where the sliding "
          f"peak-to-peak gap exceeds 0.1 gap (`hysteresis.down_ramp_offset`); fold {f['value']:.4f} m/s:\n")
    print("| ramp time [s] | rate [m/s per s] | offset [m/s] | offset / fold | wall [s] |")
    print("|---|---|---|---|---|")
    offs, within = [], []
    for T in (0.5, 1.0, 2.0, 4.0, 8.0):
        t0 = time.perf_counter()
        r = down_ramp_offset(model, o.y0, U_hi, U_lo, T)
        w = time.perf_counter() - t0
        if r["offset_censored"]:
            print(f"| {T:g} | {r['rate']:.4g} | below {r['U0_offset_below']:.4f} |  | {w:.1f} |")
        else:
            offs.append(r["U0_offset"])
            if abs(r["U0_offset"] / f["value"] - 1) < 0.03:
                within.append(r["rate"])
            print(f"| {T:g} | {r['rate']:.4g} | {r['U0_offset']:.4f} | {r['U0_offset'] / f['value']:.4f} | {w:.1f} |")
    print(f"\nRamps whose offset lies within 3 % of the fold: rates {', '.join(f'{x:g}' for x in within) or 'none'} "
          f"m/s per s.")
    if len(offs) >= 3 and offs[-1] > offs[-2] > offs[-3]:
        o1, o2, o3 = offs[-3:]
        q = (o2 - o1) / (o3 - o2)
        a = np.log(q) / np.log(2.0)
        U_star = o3 + (o3 - o2) / (q - 1)
        print(f"The three slowest ramps (rates halving) fit offset = U* - c rate^a with a = {a:.3f}, "
              f"U* = {U_star:.4f} m/s: the quasi-static limit of the ramps, {(U_star / f['value'] - 1) * 100:+.2f} % "
              f"from the fold of the continuation.")


def flow():
    """The second, caveated example: the flow inlet of sidlof2005_fscale."""
    params = get_preset("sidlof2005_fscale")  # the branch docs/bifurcation.md describes
    model = Model.from_params(params)
    prob = OrbitProblem(model)
    th = find_threshold(model)
    print(f"Preset `{params.name}`: U0_crit = {th.U0_crit:.5f} m/s, f_crit = {th.f_crit:.3f} Hz, "
          f"first Lyapunov coefficient {th.lyapunov:+.3g} ({th.criticality}); "
          f"g_closure = {params.numerics.g_closure * 1e3:g} mm, gap = {params.geometry.gap * 1e3:g} mm, "
          f"dt = {params.numerics.dt:g} s.\n")
    br, wall = _timed_branch(prob, th)
    print(f"Branch: {len(br.orbits)} orbits in {wall:.1f} s wall (2 shared cores under load); "
          f"stopped: {br.message}.\n")
    _special_table(br, mult_fmt=".3g")
    _start_and_normal_form(br, th, params)
    near = min(br.orbits, key=lambda x: abs(x.value - 2.8))
    o = shoot(prob, near.y0, near.period, 2.8)
    run = simulate(model, 2.8, 0.4)
    m = vibration_measures(run)
    y_run = np.array([float(run[v].values[-1]) for v in ("V1", "V2", "V1_dot", "V2_dot")])
    print("| at U0 = 2.8 m/s | continued orbit | settled run (0.4 s) | difference |")
    print("|---|---|---|---|")
    for lab, a, b in (("F0 [Hz]", o.F0, m["F0"]), ("amplitude [mm]", o.measures["amplitude"] * 1e3,
                                                   m["amplitude"] * 1e3),
                      ("peak impact stress [Pa]", o.measures["peak_stress"], m["peak_impact_stress"])):
        print(f"| {lab} | {a:.5g} | {b:.5g} | {(a / b - 1) * 100:+.3f} % |")
    import phonation_sweep.solvers.orbits as orbits_mod
    step0 = orbits_mod.FD_STEP
    print("\n| finite-difference step (of the state scales) | abs(trivial multiplier - 1) at 2.8 m/s | leading multiplier |")
    print("|---|---|---|")
    for h in (1e-6, 1e-5, 1e-4, 1e-3):
        orbits_mod.FD_STEP = h
        r, M, f, dp, st = orbits_mod.jacobian(prob, o.y0, o.period, 2.8)
        mu, tr = orbits_mod.floquet(M, f)
        print(f"| {h:g}{' (used)' if h == step0 else ''} | {abs(tr - 1):.2g} | {mu[0].real:.4f} |")
    orbits_mod.FD_STEP = step0
    print(f"\nFloquet multipliers at 2.8 m/s: {', '.join(f'{x:.3g}' for x in o.multipliers)} "
          f"(trivial {o.trivial_multiplier.real:.4f}); stable: {o.stable}.\n")
    fold = min(x.value for x in br.orbits)
    pd = [p for p in br.special if p["kind"] == "period_doubling" and not p["near_corner"]]
    print(f"Down ramps from the 2.8 m/s orbit to 0.4 m/s (fold of period-one orbits at {fold:.4f} m/s; "
          f"period doubling at {pd[-1]['value']:.4f} m/s):\n" if pd else "")
    print("| ramp time [s] | rate [m/s per s] | offset from the shot orbit [m/s] | offset / fold | "
          "offset from the run's last state [m/s] | offset / fold |")
    print("|---|---|---|---|---|---|")
    for T in (1.0, 2.0, 4.0, 8.0):
        cells = []
        for y in (o.y0, y_run):
            r = down_ramp_offset(model, y, 2.8, 0.4, T)
            off = f"below {r['U0_offset_below']:.4f}" if r["offset_censored"] else f"{r['U0_offset']:.4f}"
            cells += [off, "" if r["offset_censored"] else f"{r['U0_offset'] / fold:.3f}"]
        print(f"| {T:g} | {r['rate']:.2f} | " + " | ".join(cells) + " |")
    # the period-two orbit below the period doubling: shot from a settled run, continued down
    from phonation_sweep.solvers.continuation import continue_branch
    from phonation_sweep.solvers.orbits import section_guess

    U2 = 0.9 * pd[-1]["value"]
    run2 = simulate(model, U2, 0.5, y0=o.y0)
    m2 = vibration_measures(run2)
    ys = np.column_stack([run2[v].values for v in ("V1", "V2", "V1_dot", "V2_dot")])
    y2, _ = section_guess(run2.time.values, ys, run2.gap.values)
    o2 = shoot(prob, y2, m2["period_multiplicity"] / m2["F0"], U2)
    b2 = continue_branch(prob, o2, p_min=0.3, p_max=pd[-1]["value"], max_points=40, direction=-1)
    print(f"\nPeriod-two orbit shot from a run at {U2:.4f} m/s (the run: multiplicity "
          f"{m2['period_multiplicity']:g}), period {o2.period * 1e3:.3f} ms, multipliers "
          f"{', '.join(f'{x:.3g}' for x in o2.multipliers)}; continued down over {len(b2.orbits)} orbits "
          f"to {b2.orbits[-1].value:.4f} m/s ({b2.message}).  Its special points:\n")
    print("| special point | U0 [m/s] | pattern frequency 1/T [Hz] | amplitude [mm] | note |")
    print("|---|---|---|---|---|")
    for p in b2.special:
        note = ("nearest-1 multipliers either side: " + ", ".join(f"{x.real:.3g}" for x in p["multipliers_nearest_one"])
                if p["kind"] == "fold" else "")
        print(f"| {p['kind']} | {p['value']:.4f} | {p['F0']:.2f} | {p['amplitude'] * 1e3:.4f} | {note} |")
    print("\nCorner (fold) of the branch from the Hopf point against the closure gap:\n")
    print("| g_closure [mm] | U0_crit [m/s] | fold U0 [m/s] | hysteresis width U0_crit - fold [m/s] |")
    print("|---|---|---|---|")
    for gc in (0.01e-3, 0.02e-3, 0.04e-3):
        mq = Model.from_params(params.with_overrides({"g_closure": gc}))
        tq = find_threshold(mq)
        b = branch_from_hopf(OrbitProblem(mq), tq, 0.3, 3.0)
        f = min(x.value for x in b.orbits)
        print(f"| {gc * 1e3:g} | {tq.U0_crit:.4f} | {f:.4f}{'' if b.corner else ' (no corner: ' + b.message + ')'} | "
              f"{tq.U0_crit - f:.4f} |")


def speed():
    """The ``bifurcation_speed`` block: ``benchmarks/bench_bifurcation.measure()`` (a branch with each
    corrector, points 0 and 99 of the hysteresis study fast and careful) as a table and its verdicts."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    from bench_bifurcation import measure, study_minutes

    m = measure()
    base = m["baseline"]
    newton, qn = m["branches"]
    lo, hi = sorted((m["load_before"], m["load_after"]))
    print(f"CPU time (`time.process_time`) on {m['cores']} cores, load average {lo:.1f}-{hi:.1f} "
          f"(`benchmarks/bench_bifurcation.py`, written by `scripts/bifurcation_report.py speed --write`); "
          f"the baseline, 1 s of simulated vibration at 2.8 m/s in the same process, took {base:.2f} s CPU.\n")
    print("| what | Newton (careful) | quasi-Newton / fast path | ratio |")
    print("|---|---|---|---|")
    print(f"| branch of `sidlof2005` (flow inlet), Hopf point to 3 m/s, both pieces | {newton['orbits']} orbits, "
          f"{newton['cpu']:.1f} s CPU ({newton['cpu'] / base:.1f} x baseline) | {qn['orbits']} orbits, {qn['cpu']:.1f} s "
          f"CPU ({qn['cpu'] / base:.1f} x baseline) | {newton['cpu'] / qn['cpu']:.2g} |")
    for p in m["points"]:
        v = p["values"]
        print(f"| study point {p['index']} of `studies/{m['study']}` (gap {v['gap'] * 1e3:g} mm, V_sub "
              f"{v['V_sub'] * 1e6:.3g} cm^3) | {p['cpu_careful']:.1f} s CPU | {p['cpu_fast']:.1f} s CPU | "
              f"{p['cpu_careful'] / p['cpu_fast']:.2g} |")
    verdict = {b["name"]: "met" if b["cpu"] <= 60 * b["orbits"] / 50 else "NOT met" for b in m["branches"]}
    fast_min, careful_min = study_minutes(m)
    worst = {k: max(abs(p["rel_diff"][k]) for p in m["points"]) for k in m["points"][0]["rel_diff"]}
    print(f"\nThe issue's target for a branch, about 50 orbits in at most 60 s of one core: {verdict[newton['name']]} "
          f"with Newton, {verdict[qn['name']]} with the quasi-Newton corrector.  The two correctors' corners (the "
          f"flow inlet's fold) differ by {abs(qn['fold'] / newton['fold'] - 1):.1e} relative.  At the study points, "
          f"fast / careful - 1 is at most {worst['U0_offset_fold']:.1e} in U0_offset_fold, "
          f"{worst['hysteresis_width']:.1e} in the hysteresis width, {worst['amplitude_at']:.1e} in amplitude_at "
          f"and {worst['F0_at']:.1e} in F0_at (status: {', '.join(sorted({p['status'] for p in m['points']}))}).  "
          f"Extrapolated from their mean CPU per point, the 10 x 10 study on 2 workers takes about "
          f"{fast_min:.1f} min fast and {careful_min:.1f} min careful, worker start-up left out (target <= 15 min: "
          f"{'met' if fast_min <= 15 else 'NOT met'}).")


def study():
    """The ``bifurcation_study`` block: ``make hysteresis``'s sweep (studies/hysteresis_cavity.toml on 2
    workers, the command line in a child process, into a temporary folder), its wall time and what
    the cube holds."""
    import os
    import subprocess
    import tempfile

    import xarray as xr

    from phonation_sweep.io.output import decode_cube

    root = Path(__file__).resolve().parents[1]
    toml = root / "studies" / "hysteresis_cavity.toml"
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "hysteresis_cavity.nc"
        load0 = os.getloadavg()[0]
        t0 = time.perf_counter()
        r = subprocess.run([sys.executable, "-m", "phonation_sweep", "sweep", str(toml), "--out", str(out),
                            "--workers", "2"], cwd=tmp, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        load1 = os.getloadavg()[0]
        if r.returncode != 0:
            raise SystemExit(f"the sweep failed (exit {r.returncode}): {r.stderr[-2000:]}")
        with xr.open_dataset(out) as ds:
            d = decode_cube(ds.load())
    status = d["bifurcation_status"].values.ravel().tolist()
    n, ok = len(status), status.count("ok")
    fold, width = d["U0_offset_fold"].values, d["hysteresis_width"].values
    lo, hi = sorted((load0, load1))
    print(f"`make hysteresis` (the sweep on 2 workers, worker start-up and compilation included; load average "
          f"{lo:.1f}-{hi:.1f} on {os.cpu_count()} cores): **{wall:.0f} s of wall time for the {n} points ({ok} ok)**, "
          f"against the target of 15 min ({'met' if wall <= 900 else 'NOT met'}); U0_offset_fold "
          f"{np.nanmin(fold):.3g}-{np.nanmax(fold):.3g} m/s, hysteresis width {np.nanmin(width):.3g}-"
          f"{np.nanmax(width):.3g} m/s.")


SECTIONS = {"cavity": cavity, "flow": flow, "speed": speed, "study": study}


def main(which=("cavity", "flow"), write=False):
    import io
    from contextlib import redirect_stdout

    blocks = {}
    for w in which:
        buf = io.StringIO()
        with redirect_stdout(buf):
            SECTIONS[w]()
        blocks[f"bifurcation_{w}"] = buf.getvalue().strip() + "\n"
        print(f"<!-- scripts/bifurcation_report.py: {w} -->\n\n{blocks[f'bifurcation_{w}']}")
    if write:   # the blocks <!-- begin:bifurcation_cavity/flow/speed/study --> of docs/bifurcation.md
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from airways_tables import write_blocks
        write_blocks(blocks)


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if a != "--write"]
    main(tuple(args) or ("cavity", "flow"), write="--write" in sys.argv[1:])
