"""Model families beside the seed's (physics/families): parameters, threshold and solver, checked
against published numbers and against derivations that do not use the toolkit's code."""
import json
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from phonation_sweep.cli import main
from phonation_sweep.physics.families import family_owning
from phonation_sweep.physics.params import ParameterError
from phonation_sweep.physics.presets import PRESETS, get_preset, preset_family, preset_origins
from phonation_sweep.solvers.bracketing import FOUND, NONE, bracket_threshold
from phonation_sweep.solvers.threshold import find_threshold

FAMILY_PRESETS = [n for n in PRESETS if preset_family(n) != "sidlof2005"]


def test_bracketing_is_a_pure_bisection():
    status, x, w, _ = bracket_threshold(lambda d, g: (d - 1.2345, 7.0, g, 0), 0.1, 3.0, 0.25, 1e-6)
    assert status == FOUND and abs(x - 1.2345) < 1e-6 and w == 7.0
    assert bracket_threshold(lambda d, g: (-1.0, 0.0, g, 0), 0.1, 3.0, 0.25, 1e-6)[0] == NONE


@pytest.mark.parametrize("name", FAMILY_PRESETS)
def test_every_family_value_has_an_origin(name):
    p = get_preset(name)
    origins = preset_origins(name)
    assert set(p.flat()) <= set(origins), set(p.flat()) - set(origins)
    assert p.family == preset_family(name) and p.validate() is p


def test_another_familys_parameter_is_refused_in_one_line(capsys):
    p = get_preset("steinecke_herzel1995")
    with pytest.raises(ParameterError) as e:
        p.with_overrides({"eta": 1.5})
    msg = str(e.value)
    assert "\n" not in msg and "sidlof2005" in msg and "two_mass" in msg
    assert family_owning("K") == "body_cover" and family_owning("Q") == "two_mass"
    assert main(["threshold", "--preset", "steinecke_herzel1995", "--set", "eta=1.5"]) == 2
    assert main(["params", "--preset", "story_titze1995", "--set", "Q=0.5"]) == 2
    assert main(["params", "--preset", "steinecke_herzel1995", "--set", "Q=-1"]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and "Q = -1.0 is out of range" in err
    q = p.with_overrides({"a0": "4e-6", "Q": "0.6"})
    assert (q.a01, q.a02, q.Q) == (4e-6, 4e-6, 0.6)
    with pytest.raises(ParameterError):
        p.with_overrides({"a0": 4e-6, "a01": 5e-6})


def test_params_json_exports_the_family(capsys):
    assert main(["params", "--json", "--preset", "ishizaka_flanagan1972"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["family"] == "two_mass" and d["parameters"]["k1"] == 80.0
    assert d["parameter_units"]["k1"] == "N/m" and d["parameter_ranges"]["Q"]["hi"] == 10
    assert len(d["state"]) == 8 and "Ishizaka" in d["origins"]["m1"]


def _linear_threshold_by_hand(p):
    """Gamma [N/m] at the Hopf point of the symmetric two-mass mode, from the textbook 2-DOF
    system M x'' + R x' + (K - Gamma [[1, -1], [0, 0]]) x = 0 (Lucero & Koenig 2005)."""
    M = np.diag([p.m1, p.m2])
    R = np.diag([p.r1, p.r2])
    K = np.array([[p.k1 + p.kc, -p.kc], [-p.kc, p.k2 + p.kc]])

    def growth(G):
        Kg = K - G * np.array([[1.0, -1.0], [0.0, 0.0]])
        A = np.block([[np.zeros((2, 2)), np.eye(2)], [-np.linalg.solve(M, Kg), -np.linalg.solve(M, R)]])
        return np.linalg.eigvals(A).real.max()

    return brentq(growth, 1.0, 200.0, xtol=1e-10)


def test_ishizaka_flanagan_linear_threshold_matches_lucero_koenig_2005():
    # Lucero & Koenig 2005 (JASA 118:2798): the IF72 set's linear threshold is a negative stiffness
    # Gamma_th = 47.80 N/m, i.e. P_s,th / x0 = 6.83e5 N/m^3 (x0 the rest half-width)
    p = get_preset("ishizaka_flanagan1972")
    r = find_threshold(p, criticality="none")
    assert r.status == "ok" and r.kind == "flutter" and math.isnan(r.U0_crit)
    assert abs(r.extra["Gamma"] / 47.80 - 1) < 0.005
    assert abs(r.extra["P_sub_over_x0"] / 6.83e5 - 1) < 0.005
    # and agrees with the hand-built linear system to the bisection tolerance (0.01 Pa)
    G = _linear_threshold_by_hand(p)
    assert r.P_sub_crit == pytest.approx(G * p.a01 / (2 * p.l) / (2 * p.l * p.d1), abs=0.02)
    assert "convergent branch" in r.extra["branch"]


def test_smooth_branches_of_a_non_rectangular_rest_glottis():
    p = get_preset("steinecke_herzel1995")
    conv = find_threshold(p.with_overrides({"a02": 4.5e-6}), criticality="none")
    assert conv.status == "ok" and conv.extra["branch"].startswith("smooth: convergent")
    div = find_threshold(p.with_overrides({"a02": 5.5e-6}), criticality="none")
    assert div.status == "none" and "divergent" in div.message


def test_symmetric_folds_move_symmetrically_and_q_breaks_it():
    from phonation_sweep.solvers.simulate import simulate
    p = get_preset("steinecke_herzel1995")
    ds = simulate(p, None, 0.05, P_lung=800.0)
    assert np.array_equal(ds["x_lower_left"].values, ds["x_lower_right"].values)
    ds = simulate(p.with_overrides({"Q": 0.7}), None, 0.05, P_lung=800.0)
    assert not np.allclose(ds["x_lower_left"].values, ds["x_lower_right"].values)
    with pytest.raises(ParameterError, match="U0"):
        simulate(p, 2.0, 0.05)


def test_family_run_feeds_measures_sound_and_converges_in_dt():
    from phonation_sweep.analysis.measures import vibration_measures as measures
    from phonation_sweep.analysis.sound import radiated_pressure
    from phonation_sweep.solvers.simulate import simulate
    p = get_preset("steinecke_herzel1995")
    F0 = []
    for dt in (2e-5, 1e-5):
        ds = simulate(p.with_overrides({"dt": dt}), None, 0.4, P_lung=800.0)
        m = measures(ds)
        assert ds.attrs["status"] == "ok" and m["settled"] and m["impacts_per_period"] == 1
        F0.append(m["F0"])
        # impacts are located as events: the located times lie within a step of the sampled contact
        t, c = ds["time"].values, ds["in_contact"].values > 0.5
        first = t[np.flatnonzero(c)[0]]
        assert 0 <= first - ds["impact_time"].values[0] < dt
    assert abs(F0[1] / F0[0] - 1) < 1e-3
    assert np.isfinite(radiated_pressure(ds).values).all()


@pytest.mark.slow
def test_steinecke_herzel_onset_near_240_pa_and_twice_the_linear_threshold():
    # Steinecke & Herzel 1995, Fig. 5: the symmetric standard set starts to oscillate near
    # Ps = 0.0024 g/(cm ms^2) = 240 Pa
    from phonation_sweep.solvers.family_onset import lowest_sustained
    p = get_preset("steinecke_herzel1995")
    lin = find_threshold(p, criticality="none").P_sub_crit
    onset = lowest_sustained(p, lin, 4 * lin, 0.01)
    assert abs(onset / 240.0 - 1) < 0.10
    # over a cycle only the convergent half is driven: about twice the linear (convergent-branch) one
    assert 1.7 < onset / lin < 2.1


@pytest.mark.slow
def test_asymmetric_model_locks_one_to_one_at_q_06():
    # Steinecke & Herzel 1995: at the standard Ps = 800 Pa the asymmetric model with Q = 0.6
    # vibrates 1:1 locked (both sides at one frequency, one maximum per period)
    from phonation_sweep.analysis.side_measures import side_measures
    from phonation_sweep.solvers.simulate import simulate
    p = get_preset("steinecke_herzel1995")
    s = side_measures(simulate(p.with_overrides({"Q": 0.6}), None, 1.0, P_lung=800.0))
    assert s["ratio"] == pytest.approx(1.0, abs=1e-3) and s["maxima_left"] == s["maxima_right"] == 1
    s = side_measures(simulate(p.with_overrides({"Q": 0.3}), None, 1.0, P_lung=800.0))
    assert s["ratio"] > 1.5        # far from symmetric the sides unlock


def test_a_study_names_the_family_through_its_preset(tmp_path):
    import xarray as xr

    from phonation_sweep.sweeps.study import load_study, parse_study
    from phonation_sweep.sweeps.sweep import run_sweep
    from phonation_sweep.sweeps.units import StudyError

    assert load_study("studies/two_mass_asymmetry.toml").base.family == "two_mass"
    raw = {"preset": "steinecke_herzel1995", "fixed": {"Ps": {"value": 0.8, "unit": "kPa"}},
           "axes": {"Q": {"values": [0.6, 1.0], "unit": "1"}, "a0": {"values": [0.05], "unit": "cm^2"}},
           "threshold": {"criticality": "none"},
           "nonlinear": {"P_lung_ratio": [2.5], "duration": {"value": 0.6, "unit": "s"},
                         "measures": ["F0", "regular"]}}
    study = parse_study(raw, "tiny")
    ds = xr.open_dataset(run_sweep(study, tmp_path / "c.nc", serial=True, progress=False))
    assert ds.attrs["family"] == "two_mass" and ds.attrs["preset"] == "steinecke_herzel1995"
    lin = find_threshold(get_preset("steinecke_herzel1995"), criticality="none").P_sub_crit
    assert float(ds["P_sub_crit"].sel(Q=1.0, a0=5e-6)) == pytest.approx(lin)
    assert (ds["F0"].values > 0).all()
    for bad in ({"axes": {"eta": {"values": [1.5], "unit": "1"}}},
                {"fixed": {"Q": {"value": -1, "unit": "1"}}},
                {"threshold": {"U0_range": {"start": 0.1, "stop": 5, "unit": "m/s"}}},
                {"nonlinear": {"U0": {"values": [2.0], "unit": "m/s"}, "duration": {"value": 0.1, "unit": "s"}}}):
        with pytest.raises(StudyError):
            parse_study({**raw, **bad}, "bad")


def test_body_cover_threshold_matches_a_hand_built_three_mass_system():
    # the Story & Titze 1995 equations linearised at rest (cubic terms vanish): one fold's symmetric mode,
    # x = [x_l, x_u, x_B], with the convergent-branch driving stiffness Gamma on the lower cover mass
    # (a rectangular rest glottis, so that the rest position is the equilibrium at every pressure)
    p = get_preset("story_titze1995")
    p = p.with_overrides({"a0": p.a01})
    d_l, d_u, d_B = (2 * z * math.sqrt(m * k) for z, m, k in
                     ((p.zeta_l, p.m_l, p.k_l), (p.zeta_u, p.m_u, p.k_u), (p.zeta_B, p.M, p.K)))
    M = np.diag([p.m_l, p.m_u, p.M])
    K = np.array([[p.k_l + p.k_c, -p.k_c, -p.k_l], [-p.k_c, p.k_u + p.k_c, -p.k_u],
                  [-p.k_l, -p.k_u, p.k_l + p.k_u + p.K]])
    R = np.array([[d_l, 0, -d_l], [0, d_u, -d_u], [-d_l, -d_u, d_l + d_u + d_B]])
    x0 = p.a01 / (2 * p.L)

    def eigenvalues(Ps):
        G = 2 * p.L * p.T_l * Ps / x0
        Kg = K - G * np.array([[1.0, -1.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
        A = np.block([[np.zeros((3, 3)), np.eye(3)], [-np.linalg.solve(M, Kg), -np.linalg.solve(M, R)]])
        return np.linalg.eigvals(A)

    r = find_threshold(p, criticality="none", P_lung_range=(10.0, 1000.0))
    Pc = brentq(lambda Ps: eigenvalues(Ps).real.max(), 10.0, 1000.0, xtol=1e-8)
    lam = eigenvalues(Pc)[np.argmax(eigenvalues(Pc).real)]
    # the hand-built system's eigenvalue that crosses at Pc is real (the driving stiffness on x_l
    # overcomes the stiffness): a divergence, without a frequency
    assert lam.imag == 0
    assert r.status == "ok" and r.kind == "divergence" and math.isnan(r.f_crit)
    assert r.P_sub_crit == pytest.approx(Pc, abs=0.02)


def test_free_undamped_folds_keep_their_energy():
    # no pressure, no dampers, no contact: RK4 keeps E = sum m v^2/2 + springs' k d^2/2 to O(dt^4)
    from phonation_sweep.physics.families.two_mass import network
    from phonation_sweep.solvers.simulate import simulate
    p = get_preset("steinecke_herzel1995").with_overrides({"r1": 0, "r2": 0, "Q": 0.7})
    net = network(p)
    y0 = np.array([2e-5, -3e-5, 1e-5, 2e-5, 0, 0, 0, 0])

    def energy(y):
        x, v = y[:4], y[4:]
        e = 0.5 * np.sum(net.m * v * v)
        for i, j, k in zip(net.sp_i, net.sp_j, net.sp_k):
            d = x[i] - (x[j] if j >= 0 else 0.0)
            e += 0.5 * k * d * d
        return e

    ds = simulate(p, None, 0.2, P_lung=0.0, y0=y0)
    y1 = np.array(json.loads(ds.attrs["final_state"]))
    assert ds.attrs["n_impacts"] == 0 and abs(energy(y1) / energy(y0) - 1) < 1e-7


def test_praat_hears_the_two_mass_runs_F0(tmp_path):
    # the family's run through the same sound path: Praat's pitch of the radiated-pressure WAV is our F0
    import parselmouth
    from parselmouth.praat import call

    from phonation_sweep.analysis.measures import vibration_measures
    from phonation_sweep.analysis.sound import write_calibrated_wav
    from phonation_sweep.solvers.simulate import simulate
    ds = simulate(get_preset("steinecke_herzel1995"), None, 0.4, P_lung=800.0)
    m = vibration_measures(ds, distance=0.2)
    snd = parselmouth.Sound(str(write_calibrated_wav(ds, tmp_path / "v.wav", r=0.2)))
    t0 = float(ds.time[0]) + m["transient_length"]
    f0 = call(snd.to_pitch(pitch_floor=75.0, pitch_ceiling=600.0), "Get mean", t0, snd.xmax, "Hertz")
    assert m["state"] == "periodic" and f0 == pytest.approx(m["F0"], rel=1e-3)


def test_body_cover_pressures_are_story_titzes_without_a_vocal_tract():
    # Story & Titze 1995's driving pressures with P_e = 0 (their "original" formulation, as the public
    # implementations give it): open P_l = P_s (1 - (a_min/a_l)^2), P_u = 0; upper mass colliding P_l = P_s;
    # lower mass colliding P_l = 0; forces P L T on the cover masses only, both folds alike
    from phonation_sweep.physics.families.body_cover import network
    from phonation_sweep.physics.families.lumped import AUX_F1L, AUX_F1R
    p = get_preset("story_titze1995")
    net = network(p)
    x0, Ps = p.a01 / (2 * p.L), 800.0

    def forces(xl, xu):
        y = np.zeros(12)
        y[[0, 3]], y[[1, 4]] = xl, xu
        dy, aux = net.rate(y, Ps)
        springs, _ = net.rate(y, 0.0)
        return (dy[6:] - springs[6:]) * net.m, aux      # the pressure forces alone [N]

    a1, a2 = p.a01 + 2 * p.L * 0.3 * x0, p.a02 - 2 * p.L * 0.2 * x0     # convergent, open
    f, aux = forces(0.3 * x0, -0.2 * x0)
    Fl = p.L * p.T_l * Ps * (1 - (a2 / a1) ** 2)
    assert f[[0, 3]] == pytest.approx([Fl, Fl], rel=1e-12) and aux[AUX_F1L] == aux[AUX_F1R]
    assert np.abs(f[[1, 2, 4, 5]]).max() < 1e-15                             # upper cover and body: none
    f, _ = forces(0.3 * x0, -1.5 * x0)                                       # upper colliding (force aside)
    assert f[0] == pytest.approx(p.L * p.T_l * Ps, rel=1e-12)
    f, _ = forces(-1.5 * x0, 0.3 * x0)                                       # lower colliding
    assert np.abs(f).max() < 1e-15


def test_body_cover_cover_damping_switches_with_its_masss_collision():
    # d = 2 zeta sqrt(m k) on the cover-body velocity: zeta_l / zeta_u open, zeta_*_closed while that mass collides
    from phonation_sweep.physics.families.body_cover import network
    p = get_preset("story_titze1995")
    net = network(p)
    x0, v = p.a01 / (2 * p.L), 1e-3

    def damping(xl, xu, mass):          # -d(force on mass)/d(its own velocity), the other velocities zero
        y = np.zeros(12)
        y[[0, 3]], y[[1, 4]] = xl, xu
        y1 = y.copy()
        y1[6 + mass] = v
        return -(net.rate(y1, 0.0)[0][6 + mass] - net.rate(y, 0.0)[0][6 + mass]) * net.m[mass] / v

    d = {k: 2 * z * math.sqrt(m * kk) for k, z, m, kk in
         (("l", p.zeta_l, p.m_l, p.k_l), ("u", p.zeta_u, p.m_u, p.k_u),
          ("lc", p.zeta_l_closed, p.m_l, p.k_l), ("uc", p.zeta_u_closed, p.m_u, p.k_u))}
    assert damping(0.2 * x0, 0.2 * x0, 0) == pytest.approx(d["l"], rel=1e-9)
    assert damping(0.2 * x0, 0.2 * x0, 1) == pytest.approx(d["u"], rel=1e-9)
    assert damping(-1.5 * x0, 0.2 * x0, 0) == pytest.approx(d["lc"], rel=1e-9)
    assert damping(-1.5 * x0, 0.2 * x0, 1) == pytest.approx(d["u"], rel=1e-9)
    assert damping(0.2 * x0, -1.5 * x0, 1) == pytest.approx(d["uc"], rel=1e-9)
    assert p.zeta_l_closed > p.zeta_l and p.zeta_u_closed > p.zeta_u


def test_body_cover_threshold_scales_with_the_rest_half_width():
    # at a01 = a02 the linearised branch sees Gamma = 2 L T_l Ps / x0 and nothing else of x0: P_sub,crit / x0
    # is one number (the Lucero & Koenig 2005 form)
    p = get_preset("story_titze1995")
    ratios = []
    for x0 in (0.18e-3, 0.54e-3):
        r = find_threshold(p.with_overrides({"a0": 2 * p.L * x0}), criticality="none", tol=1e-6)
        ratios.append(r.P_sub_crit / x0)
    assert ratios[1] == pytest.approx(ratios[0], rel=2e-3)


def test_body_cover_threshold_runs_in_the_default_range(capsys):
    # Story & Titze's case C (their rest widths, fold length and damping) has a threshold of the order of
    # 100 Pa, within the default search range
    assert main(["threshold", "--preset", "story_titze1995", "--criticality", "none", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["status"] == "ok" and d["P_sub_range"] == [10.0, 3000.0] and 50.0 < d["P_sub_crit"] < 500.0
    assert "smooth: convergent" in d["extra"]["branch"]          # x_l0 = 0.018 > x_u0 = 0.0179 cm


@pytest.mark.slow
def test_story_titze_table_iii_f0_of_cases_a_and_c():
    # Story & Titze 1995 Table III (secondary source: notes on the paper): F0 = 95 Hz (case A), 134 Hz (case C)
    # at P_L = 0.8 kPa with a trachea and a uniform 5 cm^2 vocal tract.  Without the airways ours must lie
    # within 6 %: both F0 lie far below the tube's first formant (about 500 Hz), where an inertive tract
    # shifts F0 by a few per cent (Titze 2008); 6 % is that allowance, not a fit.  Cases B and D differ
    # more (docs/models.md says why) and are reported, not asserted.
    from phonation_sweep.analysis.measures import vibration_measures
    from phonation_sweep.physics.presets.story_titze1995 import CASES
    from phonation_sweep.solvers.simulate import simulate
    p = get_preset("story_titze1995")
    assert {k: c["F0"] for k, c in CASES.items()} == {"A": 95.0, "B": 150.0, "C": 134.0, "D": 339.0}
    for case in ("A", "C"):
        m = vibration_measures(simulate(p.with_overrides(CASES[case]["set"]), None, 0.5, P_lung=800.0))
        assert m["state"] == "periodic" and m["F0"] == pytest.approx(CASES[case]["F0"], rel=0.06), case
