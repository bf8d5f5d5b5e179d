import numpy as np
import pytest
from scipy.signal import find_peaks

from phonation_sweep.solvers.calibrate import calibrate_frequency_scale, calibrate_preset
from phonation_sweep.physics.params import ParameterError
from phonation_sweep.physics.presets import get_preset, preset_calibration
from phonation_sweep.solvers.simulate import simulate
from phonation_sweep.solvers.threshold import find_threshold, linearise


@pytest.fixture(scope="module")
def thr(model):
    return find_threshold(model)


@pytest.fixture(scope="module")
def fscale_model():
    """The former default (``sidlof2005_fscale``), for checks written for its numbers."""
    from phonation_sweep.physics.model import Model
    return Model.from_params(get_preset("sidlof2005_fscale"))


@pytest.fixture(scope="module")
def fscale_thr(fscale_model):
    return find_threshold(fscale_model)


def test_preset_reproduces_seed_U0_crit(thr):
    """CI check of the seed's result (the calibrated target): U0_crit = 2.25 +- 0.02 m/s."""
    assert thr.status == "ok" and thr.kind == "flutter"
    assert abs(thr.U0_crit - 2.25) <= 0.02
    # l1 = +1.2e-6 > 0: subcritical, as the fscale variant's (same structure and flow) continued branch,
    # which bends back (tests/test_orbits.py); its ramps' hysteresis agrees (test_ramps_give_hysteresis...)
    assert thr.criticality == "subcritical" and thr.lyapunov > 0
    assert thr.P_sub_crit > 0


@pytest.mark.parametrize("name", ["sidlof2005", "sidlof2005_fscale"])
def test_stored_calibration_is_the_solution_of_the_fit(name):
    """The calibration command (``phonation-sweep calibrate``) reproduces the stored value."""
    stored = preset_calibration(name)
    rec = calibrate_preset(name)
    assert rec["parameter"] == stored["parameter"]
    assert rec["value"] == pytest.approx(stored["value"], rel=1e-5)
    assert rec["result_U0_crit"] == pytest.approx(2.25, abs=2e-4)


def test_fscale_preset_reproduces_the_former_default_exactly():
    """``sidlof2005_fscale`` is the former default: U0_crit = 2.2500 m/s at f_crit 188.3 Hz."""
    thr = find_threshold(get_preset("sidlof2005_fscale"), criticality="none")
    assert thr.U0_crit == pytest.approx(2.2500, abs=5e-5)
    assert thr.f_crit == pytest.approx(188.3, abs=0.05)
    assert calibrate_frequency_scale(get_preset("sidlof2005_fscale"))["value"] == pytest.approx(1.35746048, rel=1e-6)


def test_threshold_is_where_the_leading_eigenvalue_crosses(model, thr):
    below = linearise(model, thr.U0_crit - 2e-3).eigenvalues[0]
    above = linearise(model, thr.U0_crit + 2e-3).eigenvalues[0]
    assert below.real < 0 < above.real
    # f_crit is the crossing eigenvalue's frequency (1e-9 apart here), which moves by 1.5e-4 of
    # itself over the 2e-3 m/s to ``above``
    at = linearise(model, thr.U0_crit).eigenvalues[0]
    assert abs(at.imag) / (2 * np.pi) == pytest.approx(thr.f_crit, rel=1e-6)
    assert abs(above.imag) / (2 * np.pi) == pytest.approx(thr.f_crit, rel=1e-3)


def _growth_and_frequency(ds, V_eq, t0, t1):
    t = ds.time.values
    v = ds.V2.values - V_eq[1]
    pk, _ = find_peaks(v)
    sel = (t[pk] > t0) & (t[pk] < t1)
    tp, ap = t[pk][sel], v[pk][sel]
    return np.polyfit(tp, np.log(ap), 1)[0], 1 / np.mean(np.diff(tp))


@pytest.mark.parametrize("factor", [0.97, 1.03])
def test_small_oscillation_of_nonlinear_solver_matches_leading_eigenvalue(model, thr, factor):
    """Independent prediction: growth rate and frequency from the nonlinear solver (the issue asks
    for 10 %; they agree to about 0.2 %, so the test holds them to 2 % and 0.5 %)."""
    U0 = factor * thr.U0_crit
    lin = linearise(model, U0)
    lam = lin.eigenvalues[0]
    ds = simulate(model, U0, 0.16, initial="equilibrium", perturbation=1e-7)
    sigma, f = _growth_and_frequency(ds, lin.V_eq, 0.04, 0.16)
    assert np.sign(sigma) == np.sign(factor - 1)          # decays below, grows above
    assert sigma == pytest.approx(lam.real, rel=0.02)
    assert f == pytest.approx(abs(lam.imag) / (2 * np.pi), rel=0.005)


def test_U0_crit_converges_under_grid_refinement(preset):
    u = [find_threshold(preset.with_overrides({"n_body": n}), criticality="none", tol=1e-6).U0_crit
         for n in (32, 64, 128, 256)]
    d = np.abs(np.diff(u))
    assert d[2] < d[1] < d[0]
    assert d[2] / u[-1] < 1e-4
    assert d[0] / d[1] > 3 and d[1] / d[2] > 3        # about second order


def test_no_instability_in_range_is_a_result(model):
    r = find_threshold(model, U0_range=(0.05, 1.0))
    assert r.status == "none" and r.kind == "none" and np.isnan(r.U0_crit)


def test_equilibrium_and_rest_linearisations_differ_by_a_few_percent(fscale_model, fscale_thr):
    """About the undeformed position the threshold is lower by a few per cent (docs: 4.9 %) for
    ``sidlof2005_fscale``; the softer default preset deflects more (34 %, docs/reconstruction.md)."""
    model, thr = fscale_model, fscale_thr
    from scipy.optimize import brentq
    lam_eq = linearise(model, thr.U0_crit, about="equilibrium").eigenvalues[0]
    assert abs(lam_eq.real) < 1.0          # on the boundary
    U_rest = brentq(lambda U: linearise(model, U, about="rest").eigenvalues[0].real, 1.0, thr.U0_crit,
                    xtol=1e-5)
    assert 0.02 < (thr.U0_crit - U_rest) / thr.U0_crit < 0.08


def test_threshold_depends_on_eta_and_stays_flutter(preset):
    res = [find_threshold(preset.with_overrides({"eta": e}), criticality="none") for e in (1.1, 2.0, 4.0)]
    assert all(r.kind == "flutter" for r in res)
    assert res[1].U0_crit > res[0].U0_crit and res[1].U0_crit > res[2].U0_crit


@pytest.mark.parametrize("kw,frag", [({"U0_range": (2.0, 1.0)}, "U0_range"), ({"tol": 0.0}, "tol = 0.0"),
                                     ({"criticality": "maybe"}, "criticality = 'maybe'")])
def test_bad_threshold_arguments(model, kw, frag):
    with pytest.raises(ParameterError, match=frag):
        find_threshold(model, **kw)


def test_ramps_give_hysteresis_consistent_with_lyapunov_sign(fscale_model, fscale_thr):
    """On ``sidlof2005_fscale``: the default preset's slower growth (f_crit 139 Hz) keeps a 1 s ramp
    from 0.9 to 1.15 U0_crit below the detection level (slow passage through the Hopf point)."""
    from phonation_sweep.solvers.hysteresis import ramp_hysteresis
    model, thr = fscale_model, fscale_thr
    hy = ramp_hysteresis(model, thr.U0_crit)
    assert hy["U0_onset"] >= thr.U0_crit * 0.99          # a ramp can only delay the onset
    # l1 > 0: a subcritical Hopf point (the continued branch bends back, tests/test_orbits.py), whose
    # fold of cycles lies at about 0.67 m/s (docs/bifurcation.md), far below the down ramp's end at
    # 0.9 U0_crit: the fold still vibrates there, so the offset is censored, a bound at the ramp's end
    assert thr.criticality == "subcritical" and thr.lyapunov > 0
    assert hy["criticality"] == thr.criticality
    assert hy["offset_censored"] and np.isnan(hy["U0_offset"])
    assert hy["U0_offset_below"] == pytest.approx(0.9 * thr.U0_crit) and hy["U0_offset_below"] < hy["U0_onset"]


def test_censored_ramp_offset_is_a_bound(fscale_model):
    """A down ramp that ends while the fold still vibrates gives a bound, never a value (on
    ``sidlof2005_fscale``, which vibrates from 2.8 m/s down past 2.5 m/s)."""
    from phonation_sweep.solvers.hysteresis import down_ramp_offset
    model = fscale_model
    run = simulate(model, 2.8, 0.15)
    y0 = [float(run[v].values[-1]) for v in ("V1", "V2", "V1_dot", "V2_dot")]
    out = down_ramp_offset(model, y0, 2.8, 2.5, 0.05)
    assert out["offset_censored"] and np.isnan(out["U0_offset"]) and out["U0_offset_below"] == pytest.approx(2.5)
    with pytest.raises(ParameterError, match="U0_end"):
        down_ramp_offset(model, y0, 2.8, 3.0, 0.05)


def test_stability_figures_are_written_with_labelled_axes(model, preset, tmp_path):
    from phonation_sweep.figures.stability_plots import root_locus_figure, threshold_vs_eta_figure
    a = root_locus_figure(model, tmp_path / "locus.png", U0_values=[1.0, 2.0, 2.4])
    b = threshold_vs_eta_figure(preset, tmp_path / "eta.png", etas=[1.1, 2.0])
    assert a.stat().st_size > 1000 and b.stat().st_size > 1000


def test_divergence_is_told_from_flutter(preset, model):
    """A wide gap with a far-downstream separation point loses its static equilibrium first."""
    p = preset.with_overrides({"gap": 0.5e-3, "eta": 5.0})
    r = find_threshold(p, criticality="none")
    assert r.status == "ok" and r.kind == "divergence" and np.isnan(r.f_crit)   # a real eigenvalue has no frequency
    from phonation_sweep.physics.model import Model
    m = Model.from_params(p)
    below = linearise(m, r.U0_crit - 0.01).eigenvalues
    assert np.all(below.real < 0)
    try:
        above = linearise(m, r.U0_crit + 0.01).eigenvalues
    except ParameterError:          # no equilibrium at all beyond the fold of the static branch
        return
    lead = above[0]
    assert lead.real > 0 and abs(lead.imag) < 1e-6 * abs(below[0].imag)


def test_threshold_below_the_search_range_is_reported(preset):
    r = find_threshold(preset.with_overrides({"gap": 0.05e-3}), U0_range=(0.05, 10.0))
    assert r.status == "failed" and "lower U0_min" in r.message
    r2 = find_threshold(preset.with_overrides({"gap": 0.05e-3}), criticality="none")
    assert r2.status == "ok" and r2.U0_crit < 0.05


def test_phase_lag_between_masses_matches_the_critical_mode(model, thr):
    """The nonlinear small oscillation keeps the linear mode's w1-w2 phase difference."""
    from phonation_sweep.solvers.threshold import critical_mode
    U0 = 1.03 * thr.U0_crit
    mode = critical_mode(model, U0)
    lin = linearise(model, U0)
    ds = simulate(model, U0, 0.16, initial="equilibrium", perturbation=1e-7)
    l = model.params.geometry.l
    t = ds.time.values
    sel = (t > 0.04) & (t < 0.16)
    w_eq = (lin.V_eq[1] - l * lin.V_eq[0], lin.V_eq[1] + l * lin.V_eq[0])
    lam = lin.eigenvalues[0]
    kernel = np.exp(-(lam.real + 1j * abs(lam.imag)) * t[sel])     # undo growth and rotation
    W1 = np.mean((ds.w1.values[sel] - w_eq[0]) * kernel)
    W2 = np.mean((ds.w2.values[sel] - w_eq[1]) * kernel)
    lag = np.degrees(np.angle(W1 / W2))
    assert lag == pytest.approx(mode["phase_lag_w2_behind_w1_deg"], abs=2)
    assert abs(W2 / W1) == pytest.approx(mode["amplitude_ratio_w2_w1"], rel=0.02)
