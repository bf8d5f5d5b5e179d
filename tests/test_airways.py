"""Airways: cavity and pressure inlets, supraglottal load (issue 8, 'What it must show')."""
import numpy as np
import pytest
from scipy.optimize import brentq

from phonation_sweep.solvers import airways
from phonation_sweep.cli import main
from phonation_sweep.physics.flow import steady_pressure_eq6
from phonation_sweep.physics.model import Model
from phonation_sweep.physics.params import ParameterError
from phonation_sweep.solvers.simulate import simulate
from phonation_sweep.solvers.threshold import find_threshold
from phonation_sweep.analysis.energy import channel_energy_budget, fold_energy_balance
from phonation_sweep.analysis.measures import growth_rate_and_frequency

CAVITY = {"inlet": "cavity", "V_sub": 5e-5}
PRESSURE_TRACT = {"inlet": "pressure", "L_supra": 680.0}


@pytest.fixture(scope="module")
def cavity(preset):
    return Model.from_params(preset.with_overrides(CAVITY))


@pytest.fixture(scope="module")
def pressure_tract(preset):
    return Model.from_params(preset.with_overrides(PRESSURE_TRACT))


@pytest.fixture(scope="module")
def flow_threshold(model):
    return find_threshold(model, criticality="none")


def test_tiny_cavity_is_the_flow_inlet(preset, flow_threshold):
    """V_sub -> 0: the cavity's threshold tends to the rigid flow source's (within 0.5 %)."""
    r = find_threshold(preset.with_overrides({"inlet": "cavity", "V_sub": 1e-9}), criticality="none")
    assert r.kind == "flutter"
    assert r.U0_crit == pytest.approx(flow_threshold.U0_crit, rel=5e-3)
    assert r.f_crit == pytest.approx(flow_threshold.f_crit, rel=5e-3)
    assert r.P_sub_crit == pytest.approx(flow_threshold.P_sub_crit, rel=5e-3)


def test_huge_cavity_is_the_pressure_inlet(preset):
    """V_sub -> infinity: P_sub stops moving, so the linearised system is that of the pressure
    inlet (without L_sub) at the same mean subglottal pressure."""
    big = Model.from_params(preset.with_overrides({"inlet": "cavity", "V_sub": 1.0}))
    lam_c, _, y_c = airways.leading_eigenvalue(big, 2.0)
    pr = Model.from_params(preset.with_overrides({"inlet": "pressure"}))
    lam_p, _, y_p = airways.leading_eigenvalue(pr, y_c[5])
    assert y_p[4] == pytest.approx(y_c[4], rel=1e-6)            # same steady flow
    # the cavity adds one slow real eigenvalue (its filling, time R C -> infinity); the
    # oscillatory modes are those of the pressure inlet
    osc_c = lam_c[np.abs(lam_c.imag) > 2 * np.pi * 10]
    osc_p = lam_p[np.abs(lam_p.imag) > 2 * np.pi * 10]
    assert abs(lam_c[np.abs(lam_c.imag) <= 2 * np.pi * 10][0]) < 1.0
    assert osc_p[0].real == pytest.approx(osc_c[0].real, rel=1e-3, abs=1e-2)
    assert abs(osc_p[0].imag) == pytest.approx(abs(osc_c[0].imag), rel=1e-4)


@pytest.mark.parametrize("mfp", [0.0, 5e-6])
def test_steady_pressure_inlet_flow_satisfies_eq6(preset, mfp):
    """Fold held still at rest: the Q_in at which the kernel's Q_in' vanishes for a given P_sub
    is the flow of eq. (6), by independent quadrature, to 1e-4; with a (large) mean free path the
    Poiseuille loss carries the slip factor H / (H + 3 lambda)."""
    p = preset.with_overrides({"inlet": "pressure", "mean_free_path": mfp})
    model = Model.from_params(p)
    P = 600.0
    QF = model.flow_factor          # steady_pressure_eq6 takes U0 at the preset's U0_reference

    def kernel(Q):
        return model.loads(np.array([0, 0, 0, 0, Q]), P, phase=1, frozen=True)["P_sub"] - P

    def reference(U0):
        return steady_pressure_eq6(model.geometry, p.fluid, U0, x=[-model.geometry.params.L0],
                                   slip=3.0 * mfp)[0] - P

    Q = brentq(kernel, 1e-5, 0.1, xtol=1e-14)
    U_ref = brentq(reference, 1e-3, 10.0, xtol=1e-14)
    assert Q == pytest.approx(U_ref * QF, rel=1e-4)
    if mfp > 0:
        # the slip matters at this size: the continuum loss's flow differs by more than 10x the tolerance
        U_cont = brentq(lambda U0: steady_pressure_eq6(model.geometry, p.fluid, U0,
                                                       x=[-model.geometry.params.L0])[0] - P, 1e-3, 10.0)
        assert abs(U_ref / U_cont - 1) > 1e-3
    # and the state equation itself: Q_in' = 0 there with the fold held (V'' = 0 row)
    assert model.loads(np.array([0, 0, 0, 0, Q]), P, phase=1, frozen=True)["P_sub"] == pytest.approx(P, rel=1e-9)


@pytest.fixture(scope="module")
def cavity_threshold(cavity):
    return find_threshold(cavity, criticality="none")


@pytest.fixture(scope="module")
def tract_threshold(pressure_tract):
    return find_threshold(pressure_tract, criticality="none")


@pytest.mark.slow
@pytest.mark.parametrize("which", ["cavity", "pressure_tract"])
@pytest.mark.parametrize("factor", [0.97, 1.03])
def test_small_oscillation_matches_leading_eigenvalue(which, factor, request):
    """Nonlinear small-perturbation growth rate and frequency against the leading eigenvalue of
    the enlarged state, within 2 % and 0.5 %."""
    model = request.getfixturevalue(which)
    thr = request.getfixturevalue("cavity_threshold" if which == "cavity" else "tract_threshold")
    assert thr.kind == "flutter"
    drive = factor * (thr.U0_crit if which == "cavity" else thr.P_lung_crit)
    lam, _, y = airways.leading_eigenvalue(model, drive)
    if which == "cavity":
        ds = simulate(model, drive, 0.2, initial="equilibrium", perturbation=1e-7)
    else:
        ds = simulate(model, None, 0.2, P_lung=drive, initial="equilibrium", perturbation=1e-7)
    sigma, f = growth_rate_and_frequency(ds, y[1], 0.06, 0.2)
    assert np.sign(sigma) == np.sign(factor - 1)
    assert sigma == pytest.approx(lam[0].real, rel=0.02)
    assert f == pytest.approx(abs(lam[0].imag) / (2 * np.pi), rel=0.005)


@pytest.mark.slow
def test_cavity_mean_flow_equals_source_flow(cavity):
    """Mass conservation: over settled cycles P_sub returns to itself, so the time-mean glottal
    flow equals the source's flow (0.1 %)."""
    ds = simulate(cavity, 2.8, 0.3)
    assert ds.attrs["status"] == "ok" and ds.attrs["n_impacts"] > 20
    imp = ds.impact_time.values
    t = ds.time.values
    sel = (t >= imp[-21]) & (t < imp[-1])
    U_source = float(ds.U_source[0])
    assert ds.Q_in.values[sel].mean() == pytest.approx(U_source, rel=1e-3)
    assert ds.flow_rate.values[sel].mean() == pytest.approx(U_source, rel=1e-3)
    # the flow falls to zero by itself before closure: the flow through the throat just before
    # each closure is a small fraction of the mean
    closing = np.flatnonzero((ds.is_open.values[:-1] > 0.5) & (ds.is_open.values[1:] < 0.5))
    assert np.max(ds.flow_rate.values[closing]) < 0.02 * U_source


@pytest.mark.slow
@pytest.mark.parametrize("which", ["cavity", "pressure_tract"])
def test_fold_energy_balance_with_airways(which, request):
    """Kinetic + spring + Hertz energy of the fold changes by the aerodynamic work (with the
    inertia of the air column, Fq Q_in') minus the damping loss, through impacts and closures."""
    model = request.getfixturevalue(which)
    if which == "cavity":
        ds = simulate(model, 1.4 * request.getfixturevalue("cavity_threshold").U0_crit, 0.15)
    else:
        ds = simulate(model, None, 0.15, P_lung=1.4 * request.getfixturevalue("tract_threshold").P_lung_crit)
    assert ds.attrs["n_impacts"] >= 5
    mismatch, dissipated = fold_energy_balance(model, ds)
    assert mismatch < 2e-4 * dissipated


@pytest.mark.slow
def test_pressure_source_energy_balance(preset):
    """Energy from the lung: P_lung U_in = R_sub U_in^2 + d/dt (L_sub U_in^2 / 2) + P_sub U_in,
    integrated over the run from the recorded Q_in(t) and P_sub(t) (trapezoid, fine dt)."""
    m = Model.from_params(preset.with_overrides({"inlet": "pressure", "R_sub": 2e4, "L_sub": 580.0,
                                                 "L_supra": 680.0, "dt": 5e-6}))
    ds = simulate(m, None, 0.05, P_lung=800.0)
    t, U, Ps = ds.time.values, ds.Q_in.values, ds.P_sub.values
    source = np.trapezoid(800.0 * U, t)
    loss = np.trapezoid(2e4 * U ** 2, t)
    kinetic = 0.5 * 580.0 * (U[-1] ** 2 - U[0] ** 2)
    into_glottis = np.trapezoid(Ps * U, t)
    assert source == pytest.approx(loss + kinetic + into_glottis, rel=1e-4)
    assert loss > 5e-3 * source and kinetic != 0


def test_bad_airway_inputs_name_the_parameter(preset, capsys):
    for ov, frag in [({"V_sub": -1e-6}, "V_sub = -1e-06 m^3 is out of range"),
                     ({"P_lung": -1.0}, "P_lung = -1.0 Pa is out of range"),
                     ({"L_supra": -5.0}, "L_supra = -5.0 kg/m^4 is out of range"),
                     ({"inlet": "xyz"}, "inlet = 'xyz' is not allowed: must be one of flow, cavity, pressure")]:
        with pytest.raises(ParameterError) as exc:
            preset.with_overrides(ov)
        assert frag in str(exc.value)
    cases = [(["simulate", "--set", "V_sub=-1e-5", "--U0", "2"], "V_sub"),
             (["simulate", "--set", "inlet=pressure", "--P-lung", "-3"], "P_lung"),
             (["simulate", "--set", "L_supra=-1", "--U0", "2"], "L_supra"),
             (["simulate", "--P-lung", "800"], "--P-lung 800 is not allowed with inlet = flow"),
             (["simulate", "--set", "inlet=pressure", "--U0", "2.8"], "--U0 2.8 is not allowed with inlet = pressure"),
             (["simulate", "--set", "inlet=xyz", "--U0", "2"], "inlet = 'xyz'"),
             (["threshold", "--set", "inlet=pressure", "--P-lung-min", "500", "--P-lung-max", "100"], "P_lung range")]
    for argv, frag in cases:
        assert main(argv + (["--duration", "0.001", "--out", "/nonexistent/x.nc"] if argv[0] == "simulate" else [])) == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith("error: ") and frag in err and "\n" not in err


def test_a_parameter_the_inlet_ignores_is_refused(capsys, tmp_path):
    """--set V_sub with the flow inlet (and the like) used to be ignored silently: now one line
    naming the parameter, its value and the inlet(s) it acts with, exit 2; a study is refused when
    it is loaded (a study has one inlet), while the values every preset carries never count."""
    from phonation_sweep.sweeps.study import StudyError, parse_study

    cases = [(["threshold", "--set", "V_sub=5e-5"], "V_sub = 5e-05 m^3 has no effect with inlet = 'flow'",
              "'cavity' only"),
             (["threshold", "--set", "inlet=cavity", "--set", "R_sub=1e4"], "R_sub = 10000.0 Pa s/m^3", "'pressure'"),
             (["simulate", "--set", "inlet=pressure", "--set", "c_air=300", "--P-lung", "800"], "c_air = 300.0 m/s",
              "'cavity' only"),
             (["simulate", "--set", "P_lung=900", "--U0", "2"], "P_lung = 900.0 Pa", "'pressure' only"),
             (["simulate", "--set", "tau_fraction=0.5", "--U0", "2"], "tau_fraction = 0.5 has", "'cavity' / 'pressure'"),
             (["simulate", "--set", "inlet=cavity", "--set", "g_closure=1e-5", "--U0", "2"], "g_closure = 1e-05 m",
              "'flow' only")]
    for argv, frag, inlets in cases:
        extra = ["--duration", "0.001", "--out", str(tmp_path / "x.nc")] if argv[0] == "simulate" else []
        assert main(argv + extra) == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith("error: ") and frag in err and inlets in err and "\n" not in err
        assert not (tmp_path / "x.nc").exists()
    # applicable: accepted (the preset's own V_sub, P_lung ... never trigger the check)
    assert main(["params", "--set", "inlet=cavity", "--set", "V_sub=1e-5", "--json"]) == 0
    assert main(["params", "--set", "inlet=pressure", "--set", "L_sub=500", "--json"]) == 0
    capsys.readouterr()
    with pytest.raises(StudyError, match=r"axis V_sub = 1\.\.5 cm\^3 has no effect with inlet = 'flow'"):
        parse_study({"axes": {"V_sub": {"values": [1, 5], "unit": "cm^3"}}, "threshold": {}})
    with pytest.raises(StudyError, match=r"\[fixed\]: P_lung = 900.0 Pa has no effect with inlet = 'cavity'"):
        parse_study({"fixed": {"inlet": "cavity", "P_lung": {"value": 900.0, "unit": "Pa"}},
                     "axes": {"eta": {"values": [1.5], "unit": "1"}}, "threshold": {}})
    ok = parse_study({"fixed": {"inlet": "cavity"}, "axes": {"V_sub": {"values": [1, 5], "unit": "cm^3"}},
                      "threshold": {}})
    assert ok.params_at({"V_sub": 5e-6}).airways.V_sub == 5e-6
    study = tmp_path / "s.toml"
    study.write_text('[axes.L_sub]\nvalues = [100.0]\nunit = "kg/m^4"\n[threshold]\ncriticality = "none"\n')
    assert main(["sweep", str(study), "--out", str(tmp_path / "s.nc")]) == 2
    err = capsys.readouterr().err.strip()
    assert "L_sub = 100..100 kg/m^4 has no effect with inlet = 'flow'" in err and "\n" not in err
    assert not (tmp_path / "s.nc").exists()


def test_flow_inlet_reads_none_of_the_other_inlets_parameters(preset, model, flow_threshold):
    """What the CLI refuses for the flow inlet indeed has no effect: threshold and run identical
    bit for bit with every parameter of INLET_ONLY that does not list 'flow' changed."""
    from phonation_sweep.physics.params import INLET_ONLY
    values = {"V_sub": 1e-6, "c_air": 300.0, "P_lung": 900.0, "R_sub": 1e4, "L_sub": 300.0, "g_min": 5e-6,
              "tau_fraction": 0.5, "mean_free_path": 1e-7, "gap_fraction": 0.1}
    assert set(values) == {k for k, inlets in INLET_ONLY.items() if "flow" not in inlets}
    other = Model.from_params(preset.with_overrides(values))
    th = find_threshold(other, criticality="none")
    assert (th.U0_crit, th.f_crit) == (flow_threshold.U0_crit, flow_threshold.f_crit)
    a, b = simulate(model, 2.8, 0.03), simulate(other, 2.8, 0.03)
    assert a.attrs["n_impacts"] >= 1
    for v in ("V1", "V2", "P_sub", "Q_in", "work_aero", "work_damping"):
        assert np.array_equal(a[v].values, b[v].values), v


def test_threshold_json_reports_the_airway_keys(capsys):
    assert main(["threshold", "--set", "inlet=pressure", "--set", "L_supra=680", "--criticality", "none",
                 "--json"]) == 0
    import json
    d = json.loads(capsys.readouterr().out)
    for k in ("U0_crit", "P_sub_crit", "f_crit", "kind", "criticality", "P_lung_crit"):
        assert k in d
    assert d["kind"] == "flutter" and d["P_lung_crit"] == pytest.approx(d["P_sub_crit"])   # R_sub = 0
    assert main(["threshold", "--set", "inlet=pressure", "--P-lung-max", "1500", "--criticality", "none",
                 "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["kind"] == "none" and d["status"] == "none" and "[10, 1500] Pa" in d["message"]


def test_inlet_pressure_of_the_solved_flow_is_the_inlet_condition(preset):
    """The kernel solves V'' and Q_in' together: the pressure it integrates to x = -L0 must be the
    P_sub of the inlet condition (pressure inlet with an inertive tract, accelerating states)."""
    from phonation_sweep.solvers.airways import equilibrium_state
    for ov, drive in [({"inlet": "pressure", "L_supra": 680.0, "R_sub": 1e4, "L_sub": 300.0}, 900.0),
                      ({"inlet": "cavity", "L_supra": 680.0}, 2.5)]:
        m = Model.from_params(preset.with_overrides(ov))
        y = equilibrium_state(m, drive)
        y[4] *= 1.05
        y[3] = 0.05
        ld = m.loads(y, drive, phase=1)
        assert abs(ld["Qin_dot"]) > 1.0
        assert ld["p"][0] == pytest.approx(ld["P_sub"], rel=1e-12)
        if ov["inlet"] == "pressure":
            U, dU = 2 * preset.geometry.h * y[4], 2 * preset.geometry.h * ld["Qin_dot"]
            assert ld["P_sub"] == pytest.approx(drive - ov["R_sub"] * U - ov["L_sub"] * dU, rel=1e-12)


@pytest.mark.slow
@pytest.mark.parametrize("supra", [{}, {"R_supra": 1e4, "L_supra": 680.0}])
def test_system_energy_balance_from_lung_to_separation_point(preset, supra):
    """Lung work = subglottal losses + the air's kinetic energy in the channel + its flux out at
    x_FS (pressure work and the jet's kinetic energy, lost downstream) + the work on the walls +
    the Poiseuille dissipation, all evaluated independently from the recorded states and the
    kernel's pressure p(x), integrated over an oscillating run (no closure)."""
    P_lung, R_sub, L_sub = 900.0, 2e4, 580.0
    p = preset.with_overrides({"inlet": "pressure", "R_sub": R_sub, "L_sub": L_sub, **supra})
    m = Model.from_params(p)
    ds = simulate(m, None, 0.06, P_lung=P_lung, initial="equilibrium", perturbation=3e-5)
    assert ds.attrs["n_impacts"] == 0 and ds.gap.values.min() > 1e-4
    b = channel_energy_budget(m, ds, P_lung)
    assert b["into"] == pytest.approx(b["channel"], rel=1e-6)
    assert abs(b["into"] - b["channel"]) < 5e-3 * b["wall_abs"]
    # and the lung side, per unit depth of the half channel (U = 2 h Q)
    assert b["lung"] == pytest.approx(b["lung_side"], rel=1e-6)


def test_study_nonlinear_runs_driven_by_the_lung_pressure():
    """[nonlinear] P_lung_ratio: the run is the pressure inlet's simulate at that multiple of the
    point's P_lung_crit; U0_run is its mean inlet velocity; a U0 drive is refused for that inlet."""
    from phonation_sweep.analysis.measures import vibration_measures
    from phonation_sweep.physics.presets import get_preset
    from phonation_sweep.sweeps.study import parse_study
    from phonation_sweep.sweeps.sweep import evaluate_point

    study = parse_study({"fixed": {"inlet": "pressure"},
                         "axes": {"L_supra": {"values": [680.0], "unit": "kg/m^4"}},
                         "threshold": {"criticality": "none"},
                         "nonlinear": {"P_lung_ratio": [1.1], "duration": {"value": 0.25, "unit": "s"},
                                       "measures": ["F0", "mean_flow"]}}, name="pl")
    assert study.nonlinear.run_dim == "P_lung_ratio"
    out = evaluate_point(study, {"L_supra": 680.0})
    p = get_preset("sidlof2005").with_overrides({"inlet": "pressure", "L_supra": 680.0})
    m = vibration_measures(simulate(p, None, 0.25, P_lung=1.1 * out["P_lung_crit"]))
    # the run completed, out of validity for one reason only: the jet at the narrowest gap peaks at
    # Mach 0.306 (the same to 1e-5 with a 10x tighter rtol), above the incompressible limit 0.3,
    # while the contact stays small (penetration 5 % of the rest half-gap, limit 10 %)
    assert out["run_status"] == ["out_of_validity"] and m["validity"]["state"] == "out_of_validity"
    failed = [k for k, c in m["validity"]["checks"].items() if not c["ok"]]
    assert failed == ["mach"] and 0.3 < m["validity"]["checks"]["mach"]["value"] < 0.32
    assert "peak Mach number" in out["run_message"][0] and "delta/r" not in out["run_message"][0]
    assert out["F0"][0] == m["F0"]
    model = Model.from_params(p)
    assert out["U0_run"][0] == pytest.approx(m["mean_flow"] / (2 * p.geometry.h * model.flow_factor), rel=1e-12)
    bad = parse_study({"fixed": {"inlet": "pressure"}, "axes": {"L_supra": {"values": [680.0], "unit": "kg/m^4"}},
                       "nonlinear": {"U0": {"values": [2.0], "unit": "m/s"},
                                     "duration": {"value": 0.01, "unit": "s"}}}, name="bad")
    r = evaluate_point(bad, {"L_supra": 680.0})
    assert r["run_status"] == ["failed"] and "inlet = 'pressure'" in r["run_message"][0]


@pytest.mark.slow
def test_closure_switch_converges_and_the_viscous_squeeze_film_does_not(preset):
    """The diagnosis of docs/airways.md (closure): with the inviscid flow the closure switch at
    g_min converges at first order (the peak-stress increments halve with g_min); with the
    continuum Poiseuille loss the squeeze film's impulse ~ g_min^-1/2 makes them grow instead."""
    from phonation_sweep.analysis.measures import vibration_measures

    def stresses(viscous):
        out = []
        for g in (4e-6, 2e-6, 1e-6):
            p = preset.with_overrides({**CAVITY, "viscous": viscous, "g_min": g, "dt": 5e-6,
                                       "mean_free_path": 0.0})   # the continuum loss
            m = vibration_measures(simulate(p, 2.8, 0.4))
            assert m["settled"]
            out.append(m["peak_impact_stress"])
        d = np.diff(out)
        return d[1] / d[0]

    assert 0.3 < stresses("none") < 0.75
    assert stresses("poiseuille") > 1.0


@pytest.mark.slow
def test_closure_converges_with_the_slip_corrected_loss(preset):
    """The issue's closure criterion for the pressure inlet with an inertive tract (gentle impacts,
    the hardest case): with the default slip-corrected loss, halving g_min from its default and
    halving dt each change F0, the peak impact stress, the maximum gap, the mean flow and SPL by
    less than 0.5 %, and the stress increments shrink (first order: about halve) with g_min."""
    from phonation_sweep.analysis.measures import vibration_measures

    base = preset.with_overrides({"inlet": "pressure", "L_supra": 680.0})
    g0, dt0 = base.airways.g_min, base.numerics.dt
    assert base.airways.mean_free_path > 0

    def measures(**over):
        ds = simulate(base.with_overrides(over), None, 0.5, P_lung=2300.0)   # about 1.1 x its threshold
        m = vibration_measures(ds)
        assert m["settled"] and ds.attrs["n_impacts"] > 0
        max_gap = float(ds.gap.values[ds.time.values >= ds.time.values[-1] - 0.2].max())
        return np.array([m["F0"], m["peak_impact_stress"], max_gap, m["mean_flow"], m["SPL"]])

    ref = measures()
    for other in (measures(g_min=g0 / 2), measures(dt=dt0 / 2)):
        assert np.all(np.abs(other / ref - 1) < 5e-3), other / ref - 1
    s4, s2, s1 = (measures(g_min=g0 * k)[1] for k in (4, 2, 1))
    assert abs(s1 - s2) < 0.75 * abs(s2 - s4)
