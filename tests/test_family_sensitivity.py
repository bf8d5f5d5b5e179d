"""Local sensitivities of a model family's threshold P_sub,crit (``solvers/family_sensitivity.py``)
against differences of the family threshold search itself, on the Ishizaka & Flanagan (1972) set
(a rectangular rest glottis: the kink, convergent branch), an asymmetric two-mass set (Q = 0.8,
convergent rest glottis: a smooth branch) and the body-cover preset; plus the relations that hold
exactly (scaling invariances of the equations, module docstring of family_sensitivity)."""
import json

import numpy as np
import pytest

from phonation_sweep.physics.params import ParameterError
from phonation_sweep.physics.presets import get_preset
from phonation_sweep.physics.presets.ishizaka_flanagan1972 import ASYMMETRIC_CONVERGENT as ASYM  # convergent, smooth
from phonation_sweep.solvers.family_sensitivity import family_names, family_threshold_sensitivities
from phonation_sweep.solvers.threshold import find_threshold


def _search(p, Pc, kind):
    # from 1 Pa: the static equilibrium is continued up from low pressure (a start at 0.8 Pc finds no
    # open equilibrium for the body-cover preset's nearly rectangular rest glottis); the kind is the
    # base point's: a difference across a change of kind would be no derivative
    r = find_threshold(p, criticality="none", tol=1e-8, scan_step=0.01, P_lung_range=(1.0, 1.3 * Pc))
    assert r.status == "ok" and r.kind == kind, r
    return np.array([r.P_sub_crit, r.f_crit])


def _fd(p, name, Pc, kind, rel=1e-3, side=0):
    """d(P_sub_crit, f_crit)/dtheta: central (side 0) or second-order one-sided (+1 / -1) differences."""
    v = float(p.get(name))
    h = rel * v
    at = lambda k: _search(p.with_overrides({name: v + k * h}), Pc, kind)   # noqa: E731
    if side == 0:
        return (at(1) - at(-1)) / (2 * h)
    return side * (-3 * _search(p, Pc, kind) + 4 * at(side) - at(2 * side)) / (2 * h)


def _sens(p, lo=10.0):
    res = find_threshold(p, criticality="none", tol=1e-7, sensitivities="all", P_lung_range=(lo, 3000.0))
    assert res.status == "ok" and res.kind in ("flutter", "divergence")
    return res, res.extra["sensitivities"]


def _check_against_fd(p, one_sided=None, rtol=1e-3, lo=10.0):
    res, sens = _sens(p, lo)
    checked = 0
    for name, e in sens.items():
        if abs(e["elasticity_P_sub_crit"]) <= 0.01:
            continue
        fd = _fd(p, name, res.P_sub_crit, res.kind, side=(one_sided or {}).get(name, 0))
        assert e["dP_sub_crit"] == pytest.approx(fd[0], rel=rtol), (name, e, fd)
        if res.kind == "divergence":        # no frequency
            checked += 1
            continue
        # f_crit: relative to its own size, or to the frequency scale where it barely moves (d1, l)
        assert abs(e["df_crit"] - fd[1]) <= rtol * max(abs(fd[1]), 1e-2 * res.f_crit / abs(float(p.get(name)))), (name, e, fd)
        checked += 1
    return res, sens, checked


def _check_exact(p, sens):
    """The relations exact for the two-mass equations at any open equilibrium."""
    E = {n: e["elasticity_P_sub_crit"] for n, e in sens.items()}
    assert E["d1"] == pytest.approx(-1.0, abs=1e-5)          # P_s enters as d1 P_s
    assert E["l"] == pytest.approx(-2.0, abs=1e-5)           # ... and as l^2 d1 P_s with u = l x
    # stiffnesses by s, dampers by sqrt(s): time scaled by 1/sqrt(s), forces by s -> P_s by s
    assert E["k1"] + E["k2"] + E["kc"] + 0.5 * (E["r1"] + E["r2"]) == pytest.approx(1.0, abs=1e-5)
    # masses by s, dampers by sqrt(s): time scaled by sqrt(s) only -> P_s unchanged
    assert E["m1"] + E["m2"] + 0.5 * (E["r1"] + E["r2"]) == pytest.approx(0.0, abs=1e-5)
    # areas by s: the force is homogeneous of degree 0 in them, displacements scale by s
    assert E["a01"] + E["a02"] == pytest.approx(1.0, abs=1e-4)
    f = lambda n: float(p.get(n)) * sens[n]["df_crit"]      # noqa: E731  theta df/dtheta [Hz]
    f0 = find_threshold(p, criticality="none", tol=1e-7).f_crit
    assert abs(f("d1")) < 1e-6 * f0 and abs(f("l")) < 1e-6 * f0
    # f_crit: homogeneous of degree 1/2 in the stiffnesses, -1/2 in the masses
    fk = f("k1") + f("k2") + f("kc") + 0.5 * (f("r1") + f("r2"))
    fm = f("m1") + f("m2") + 0.5 * (f("r1") + f("r2"))
    assert fk / f0 == pytest.approx(0.5, abs=1e-5) and fm / f0 == pytest.approx(-0.5, abs=1e-5)


def test_if72_kink_against_differences_and_exact():
    p = get_preset("ishizaka_flanagan1972")
    # at a01 = a02 the convergent branch: a01 from above, a02 from below (the other side has no instability)
    res, sens, checked = _check_against_fd(p, one_sided={"a01": 1, "a02": -1, "a0": 0})
    assert res.kind == "flutter" and checked >= 11
    assert "convergent branch" in res.extra["branch"]
    # Gamma_th = 2 l d1 Ps / x0 on this branch: P_sub_crit is proportional to the rest half-width
    assert sens["a0"]["elasticity_P_sub_crit"] == pytest.approx(1.0, abs=1e-5)
    assert abs(sens["a0"]["df_crit"]) * p.a01 < 1e-6 * res.f_crit
    _check_exact(p, sens)


@pytest.mark.slow
def test_asymmetric_two_mass_against_differences_and_exact():
    p = get_preset("ishizaka_flanagan1972").with_overrides(ASYM)
    res, sens, checked = _check_against_fd(p)
    assert res.kind == "flutter" and checked >= 12 and "smooth" in res.extra["branch"]
    assert "a0" not in sens          # a01 != a02: a0 is not one parameter here
    assert abs(sens["Q"]["elasticity_P_sub_crit"]) > 0.1
    _check_exact(p, sens)


def test_static_divergence_of_the_decoupled_lower_mass_is_exact():
    """kc = 0 and heavy damping: a real eigenvalue crosses zero where the lower mass's stiffness
    k1 meets Gamma = 2 l d1 P_s / x0, so P_sub_crit = k1 x0 / (2 l d1) and its elasticities to k1 and
    a0 are 1, to d1 -1, to l -2 (x0 = a0 / 2l), to the masses and dampers 0."""
    p = get_preset("ishizaka_flanagan1972").with_overrides({"kc": 0.0, "r1": 1.0, "r2": 1.0})
    res, sens = _sens(p)
    assert res.kind == "divergence" and "real eigenvalue" in res.message
    x0 = p.a01 / (2 * p.l)
    assert res.P_sub_crit == pytest.approx(p.k1 * x0 / (2 * p.l * p.d1), abs=2e-5)   # bisection tol 1e-5 Pa
    E = {n: e["elasticity_P_sub_crit"] for n, e in sens.items()}
    for name, exact in (("k1", 1.0), ("a0", 1.0), ("d1", -1.0), ("l", -2.0), ("m1", 0.0), ("m2", 0.0),
                        ("k2", 0.0), ("r1", 0.0), ("r2", 0.0)):
        assert E[name] == pytest.approx(exact, abs=1e-4), name
    assert np.isnan(sens["k1"]["df_crit"])                  # a divergence has no frequency
    # a01 alone moves the equilibrium off the kink: an imperfection of the pitchfork, not differentiable
    assert np.isnan(sens["a01"]["dP_sub_crit"]) and "not differentiable" in sens["a01"]["note"]
    assert sens["k1"]["dP_sub_crit"] == pytest.approx(_fd(p, "k1", res.P_sub_crit, res.kind)[0], rel=1e-4)


@pytest.mark.slow
def test_body_cover_against_differences():
    p = get_preset("story_titze1995")        # its threshold lies below 10 Pa: search from 1 Pa
    # (flutter at this preset; a divergence, e.g. with more damping, is checked the same way without f_crit)
    one_sided = {"a01": 1, "a02": -1, "a0": 0} if p.a01 == p.a02 else None
    _, sens, checked = _check_against_fd(p, one_sided, rtol=3e-3, lo=1.0)
    assert checked >= 3
    E = {n: e["elasticity_P_sub_crit"] for n, e in sens.items()}
    # T_l enters only the driving force L T_l P_l (as d1 in the two-mass family): exactly -1.  (L is
    # no pure power here: with the rest areas a0i given, the rest half-widths a0i / 2L move with L.)
    assert E["T_l"] == pytest.approx(-1.0, abs=1e-5)


def test_names_applicable_absent_and_refused():
    p = get_preset("ishizaka_flanagan1972")
    names = family_names(p, "all")
    assert {"m1", "k1", "r1", "Q", "a01", "a02", "a0", "d1", "l"} <= set(names)
    for absent in ("rho", "d2", "collision_factor", "Ps", "dt", "event_tol"):
        assert absent not in names
    assert family_names(p, "k1,rho") == ["k1"]           # does not act: dropped, never zero
    for bad, words in (("Ps", "drive"), ("dt", "integrator"), ("eta", "sidlof2005")):
        with pytest.raises(ParameterError, match=words):
            family_names(p, [bad])
    q = p.with_overrides(ASYM)
    assert "a0" not in family_names(q, "all")
    assert family_names(q, ["a0", "k1"]) == ["k1"]        # a01 != a02: a0 is no single parameter here
    none = find_threshold(p, criticality="none", P_lung_range=(10.0, 50.0), sensitivities="all")
    assert none.kind == "none" and none.extra["sensitivities"] == {}
    with pytest.raises(ParameterError, match="difference"):
        family_threshold_sensitivities(p, none, "all", difference="sideways")


def test_cli_json(capsys):
    """In-process through cli.main (what `python -m phonation_sweep` calls): a subprocess would pay the
    imports and the cache load again for the same check; the module-entry path has its own tests."""
    from phonation_sweep.cli import main

    assert main(["threshold", "--preset", "ishizaka_flanagan1972", "--sensitivities", "all",
                 "--criticality", "none", "--json"]) == 0
    sens = json.loads(capsys.readouterr().out)["sensitivities"]
    assert set(sens["k1"]) == {"dP_sub_crit", "df_crit", "elasticity_P_sub_crit", "unit"}
    assert sens["k1"]["unit"] == "N/m" and "rho" not in sens
    assert main(["threshold", "--preset", "ishizaka_flanagan1972", "--sensitivities", "Ps"]) == 2
    err = capsys.readouterr().err
    assert "Ps" in err and "Traceback" not in err and err.count("\n") == 1


# ---- studies: [threshold] sensitivities, the dominant-parameter map, the SALib screening ----

STUDY = {"title": "fam", "preset": "ishizaka_flanagan1972",
         "axes": {"Q": {"values": [0.7, 1.0], "unit": "1"}, "k1": {"values": [60.0, 80.0, 100.0], "unit": "N/m"}},
         "threshold": {"sensitivities": ["k1", "kc", "Q", "rho"]}}


def test_family_study_cube_and_dominant_map(tmp_path):
    import xarray as xr

    from phonation_sweep.cli import main
    from phonation_sweep.figures.sensitivity_plots import dominant_parameter
    from phonation_sweep.sweeps.study import StudyError, parse_study
    from phonation_sweep.sweeps.sweep import run_sweep

    study = parse_study(STUDY)
    out = tmp_path / "c.nc"
    run_sweep(study, out, serial=True, progress=False)
    with xr.open_dataset(out) as ds:
        assert "dU0_crit_dk1" not in ds and ds.dP_sub_crit_dk1.attrs["units"] == "Pa/(N/m)"
        assert ds.dP_sub_crit_dQ.attrs["units"] == "Pa"
        assert np.all(np.isnan(ds.dP_sub_crit_drho.values))         # rho does not act on the threshold
        p = study.params_at({"Q": 0.7, "k1": 100.0})
        ref = find_threshold(p, criticality="none", sensitivities=["kc"]).extra["sensitivities"]["kc"]
        assert float(ds.dP_sub_crit_dkc.sel(Q=0.7, k1=100.0)) == pytest.approx(ref["dP_sub_crit"], rel=1e-9)
        dom = dominant_parameter(ds.load())
        span = {"Q": 0.3, "k1": 40.0}
        for i in range(2):
            for j in range(3):
                c = {n: abs(float(ds[f"dP_sub_crit_d{n}"][i, j])) * span[n] for n in span}
                c["kc"] = abs(float(ds.dP_sub_crit_dkc[i, j])) * 0.1 * 25.0     # not an axis: 10 % of it
                assert dom.values[i, j] == max(c, key=c.get)
    png = tmp_path / "dom.png"
    assert main(["plot", "map", str(out), "--var", "dominant_parameter", "--out", str(png)]) == 0
    assert png.stat().st_size > 0
    for bad in ("eta", "Ps"):
        with pytest.raises(StudyError, match=f"'{bad}' is not allowed"):
            parse_study({**STUDY, "threshold": {"sensitivities": [bad]}})


def test_family_screening_morris(tmp_path):
    import xarray as xr

    from phonation_sweep.sweeps.sensitivity_study import run_screening, screening_study

    pars = {"k1": {"min": 60.0, "max": 100.0, "unit": "N/m"}, "kc": {"min": 20.0, "max": 30.0, "unit": "N/m"},
            "rho": {"min": 1.1, "max": 1.3, "unit": "kg/m^3"}}
    raw = {"title": "fam_morris", "preset": "ishizaka_flanagan1972", "threshold": {"criticality": "none"},
           "sensitivity": {"method": "morris", "samples": 3, "levels": 4, "seed": 1, "parameters": pars,
                           "outputs": ["P_sub_crit", "f_crit"]}}
    study, spec, X = screening_study(raw, "fam_morris")
    out = run_screening(study, spec, X, tmp_path / "S.nc", serial=True, progress=False)
    with xr.open_dataset(out) as ds:
        mu = ds.mu_star.sel(output="P_sub_crit")
        assert float(mu.sel(parameter="k1")) > 0 and float(mu.sel(parameter="kc")) > 0
        assert float(mu.sel(parameter="rho")) == 0.0       # the air density only enters the flow
        assert int(ds.n_failed_samples.sel(output="P_sub_crit")) == 0


def test_forward_differences_agree_and_unhandled_divergences_say_so():
    from dataclasses import replace
    p = get_preset("ishizaka_flanagan1972").with_overrides(ASYM)
    res = find_threshold(p, criticality="none", tol=1e-7)
    c = family_threshold_sensitivities(p, res, ["k1", "Q"])
    f = family_threshold_sensitivities(p, res, ["k1", "Q"], difference="forward")
    for n in c:
        assert f[n]["dP_sub_crit"] == pytest.approx(c[n]["dP_sub_crit"], rel=1e-3)
    fold = replace(res, kind="divergence", message="the static equilibrium branch folds")
    e = family_threshold_sensitivities(p, fold, ["k1"])["k1"]
    assert np.isnan(e["dP_sub_crit"]) and "not computed" in e["note"]


def test_tornado_of_a_family_preset(tmp_path):
    from phonation_sweep.cli import main
    from phonation_sweep.figures.sensitivity_plots import tornado_figure
    out = tmp_path / "t.png"
    assert main(["plot", "sensitivities", "--preset", "ishizaka_flanagan1972", "--names", "k1,kc,Q", "--out", str(out)]) == 0
    assert out.stat().st_size > 0
    _, sens = _sens(get_preset("ishizaka_flanagan1972"))
    ax = tornado_figure(sens).axes[0]
    assert "P_sub_crit" in ax.get_xlabel() and ax.get_ylabel()
