"""Periodic orbits by shooting, Floquet multipliers and continuation (issue 10)."""
import numpy as np
import pytest

from phonation_sweep.solvers.continuation import (Branch, bifurcation_branch, branch_from_hopf,
                                                  continue_branch, nearest_one)
from phonation_sweep.analysis.measures import vibration_measures
from phonation_sweep.solvers.orbits import OrbitError, OrbitProblem, shoot
from phonation_sweep.solvers.simulate import simulate
from phonation_sweep.physics.model import Model
from phonation_sweep.physics.presets import get_preset
from phonation_sweep.solvers.threshold import find_threshold


@pytest.fixture(scope="module")
def model():
    """The branch structure checked here (period doubling, the closure corner) is that of the
    preset ``sidlof2005_fscale``, whose branch docs/bifurcation.md documents."""
    return Model.from_params(get_preset("sidlof2005_fscale"))


@pytest.fixture(scope="module")
def threshold(model):
    return find_threshold(model)


@pytest.fixture(scope="module")
def branch(model, threshold):
    return bifurcation_branch(OrbitProblem(model), threshold, 0.3, 3.0)


def _kind(br, kind):
    return [p for p in br.special if p["kind"] == kind]


@pytest.mark.slow
def test_branch_starts_at_the_hopf_point(branch, threshold):
    o = branch.orbits[0]
    assert abs(o.value / threshold.U0_crit - 1) < 5e-3
    assert abs(o.F0 / threshold.f_crit - 1) < 5e-3
    assert o.measures["amplitude"] < 0.05 * o.measures["g_max"]


@pytest.mark.slow
def test_square_root_law_and_subcritical_bend(branch, threshold):
    """Near the Hopf point amplitude^2 is linear in U0 - U0_crit, with the sign of l1."""
    small = [o for o in branch.orbits[:12] if o.measures["amplitude"] < 0.1 * 0.25e-3]
    assert len(small) >= 3
    U = np.array([o.value for o in small])
    A2 = np.array([o.measures["amplitude"] ** 2 for o in small])
    slope, icept = np.polyfit(A2, U, 1)        # U0 = U0_c + slope * A^2
    assert abs(icept / threshold.U0_crit - 1) < 1e-3
    assert np.sign(slope) == -np.sign(threshold.lyapunov)   # l1 > 0: bends back to lower U0
    fit = icept + slope * A2
    assert np.max(np.abs(fit - U)) < 0.05 * np.ptp(U)


@pytest.mark.slow
def test_stable_orbit_equals_settled_run(model, branch):
    """At U0 = 2.8 m/s the continued orbit, corrected to exactly 2.8, matches a long run."""
    prob = OrbitProblem(model)
    near = min(branch.orbits, key=lambda o: abs(o.value - 2.8))
    o = shoot(prob, near.y0, near.period, 2.8)
    assert o.stable and np.all(np.abs(o.multipliers) < 1)
    ds = simulate(model, 2.8, 0.4)
    m = vibration_measures(ds)
    assert m["settled"] and m["period_multiplicity"] == 1
    assert abs(o.F0 / m["F0"] - 1) < 5e-3
    assert abs(o.measures["amplitude"] / m["amplitude"] - 1) < 5e-3
    assert abs(o.measures["peak_stress"] / m["peak_impact_stress"] - 1) < 5e-3


@pytest.mark.slow
def test_floquet_multipliers(branch, model):
    """One trivial multiplier ~ 1 on every orbit away from the corner (there the map is nearly
    non-smooth and finite differences lose accuracy); stable orbits inside the unit circle; the
    stable branch loses stability through -1 (period doubling)."""
    gc, gap = model.params.numerics.g_closure, model.params.geometry.gap
    smooth = [o for o in branch.orbits if abs(o.measures["g_min"] - gc) > 0.02 * gap]
    assert len(smooth) > 0.7 * len(branch.orbits)
    for o in smooth:
        assert abs(o.trivial_multiplier - 1) < 1e-2
    top = [o for o in branch.orbits if o.value > 2.0 and o.measures["g_min"] < 0]
    assert top and all(np.max(np.abs(o.multipliers)) < 1 for o in top)
    pd = _kind(branch, "period_doubling")
    assert pd
    i = pd[-1]["index"]
    for o in branch.orbits[i:i + 2]:
        mu = o.multipliers[np.argmin(np.abs(o.multipliers + 1))]
        assert abs(mu.imag) < 1e-9 and abs(mu + 1) < 0.2


@pytest.mark.slow
def test_period_doubling_seen_in_runs(model, branch):
    """Independent check of the Floquet result: runs started on the orbit just above the period
    doubling stay period-one, just below they settle on a period-two cycle."""
    U_pd = _kind(branch, "period_doubling")[-1]["value"]
    start = min(branch.orbits, key=lambda o: abs(o.value - 2.8))
    mult = []
    for U in (U_pd * 1.1, U_pd * 0.9):
        ds = simulate(model, U, 0.5, y0=start.y0)
        mult.append(vibration_measures(ds)["period_multiplicity"])
    assert mult == [1, 2]


@pytest.mark.slow
def test_corner_at_the_closure_gap(branch, model):
    """The two pieces (from the Hopf point, from the settled run) meet where g_min = g_closure."""
    fold = _kind(branch, "fold")
    assert len(fold) == 1 and not fold[0]["smooth"]
    i = branch.joins[0]
    a, b = branch.orbits[i], branch.orbits[i + 1]
    gc = model.params.numerics.g_closure
    assert abs(a.value / b.value - 1) < 5e-3
    for o in (a, b):
        assert abs(o.measures["g_min"] - gc) < 2e-3 * model.params.geometry.gap
    assert fold[0]["value"] == min(o.value for o in branch.orbits)


def test_bad_input(model, threshold):
    prob = OrbitProblem(model)
    with pytest.raises(OrbitError, match="empty"):
        bifurcation_branch(prob, threshold, 2.0, 1.0)
    none = find_threshold(model, U0_range=(0.1, 1.0))
    with pytest.raises(OrbitError, match="no Hopf point"):
        branch_from_hopf(prob, none)
    y = np.zeros(4)
    y[1] = -0.5 * model.params.geometry.gap
    with pytest.raises(OrbitError, match="did not converge"):
        shoot(prob, y, 1e-3, 2.8, max_iter=2)
    with pytest.raises(OrbitError, match="period"):
        shoot(prob, y, -1.0, 2.8)


def test_cli_bad_input_exit_2(capsys, tmp_path):
    from phonation_sweep.cli import main

    out = tmp_path / "b.nc"
    for argv, text in ((["--U0-min", "2", "--U0-max", "1"], "empty"),
                       (["--U0-min", "0.5", "--U0-max", "1.0"], "no Hopf point")):
        assert main(["bifurcation", "--out", str(out), "--quiet", *argv]) == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith("error:") and text in err and "\n" not in err
    assert not out.exists()
    assert main(["plot", "bifurcation", str(out)]) == 2


@pytest.mark.slow
def test_cli_branch_file_and_plot(tmp_path, capsys):
    import xarray as xr
    from phonation_sweep.cli import main

    out = tmp_path / "b.nc"
    assert main(["bifurcation", "--out", str(out), "--quiet", "--U0-min", "1.9", "--U0-max", "2.6",
                 "--max-orbits", "12", "--json"]) == 0
    capsys.readouterr()
    ds = xr.load_dataset(out)
    assert ds.attrs["Conventions"] == "CF-1.8"
    for v in ("U0", "period", "amplitude", "g_min", "peak_stress", "multiplier_real", "stable"):
        assert "units" in ds[v].attrs
    assert "hopf" in list(ds.special_kind.values)
    assert main(["plot", "bifurcation", str(out), "--out", str(tmp_path / "b.png")]) == 0
    assert (tmp_path / "b.png").stat().st_size > 1000


@pytest.mark.slow
def test_leading_multiplier_predicts_decay(model, branch):
    """A perturbation of 1 % of the state scales along the leading Floquet vector of the orbit at
    2.8 m/s comes back after two periods scaled by mu^2 (finite amplitude, two periods, against
    the eigenvalue of the finite-difference monodromy)."""
    prob = OrbitProblem(model)
    near = min(branch.orbits, key=lambda o: abs(o.value - 2.8))
    o = shoot(prob, near.y0, near.period, 2.8)
    lam, vec = np.linalg.eig(o.monodromy)
    k = int(np.argmin(np.abs(lam - o.multipliers[0])))
    assert abs(lam[k].imag) < 1e-12 and abs(lam[k] / o.multipliers[0] - 1) < 1e-2
    v = vec[:, k].real
    d = v / np.max(np.abs(v / prob.scales())) * 1e-2
    yT, status, _ = prob.flow(o.y0 + d, 2 * o.period, 2.8)
    assert status == 0
    ratio = np.dot(yT - o.y0, d) / np.dot(d, d)
    assert ratio == pytest.approx(lam[k].real ** 2, rel=0.03)


# -- the cavity inlet (airways): a smooth fold of cycles ---------------------------------------
@pytest.fixture(scope="module")
def cavity():
    """(model, threshold, branch) of the default preset with the cavity inlet, continued from the
    Hopf point past the fold (20 orbits keep the branch short)."""
    m = Model.from_params(get_preset("sidlof2005").with_overrides({"inlet": "cavity"}))
    th = find_threshold(m)
    return m, th, branch_from_hopf(OrbitProblem(m), th, 0.3, 3.0, max_points=20)


@pytest.mark.slow
def test_cavity_branch_starts_at_the_hopf_point(cavity):
    m, th, br = cavity
    assert m.n_state == 6 and br.orbits[0].y0.size == 6
    o = br.orbits[0]
    assert abs(o.value / th.U0_crit - 1) < 5e-3
    assert abs(o.F0 / th.f_crit - 1) < 5e-3
    assert br.g_closure == m.params.airways.g_min


@pytest.mark.slow
def test_cavity_fold_is_smooth_with_a_multiplier_through_one(cavity):
    """The fold of cycles (the parameter's tangent component changes sign, bracketed by close
    orbits) is where the multiplier nearest +1 crosses +1; the fold lies below U0_crit (a
    subcritical branch) and before the orbit closes (g_min > g_min of the airways)."""
    m, th, br = cavity
    folds = [p for p in br.special if p["kind"] == "fold"]
    assert len(folds) == 1
    f = folds[0]
    assert f["smooth"] and f["value"] < th.U0_crit and f["g_min"] > m.params.airways.g_min
    a, b = (x.real for x in f["multipliers_nearest_one"])
    assert (a - 1) * (b - 1) < 0 and abs(a - 1) < 0.05 and abs(b - 1) < 0.05
    # the multiplier crossing, interpolated independently, sits at the same U0 as the tangent's
    i = f["index"]
    mu = [nearest_one(br.orbits[k]).real - 1 for k in (i, i + 1)]
    U = [br.orbits[k].value for k in (i, i + 1)]
    U_mu = U[0] + mu[0] / (mu[0] - mu[1]) * (U[1] - U[0])
    assert abs(U_mu / f["value"] - 1) < 2e-3


@pytest.mark.slow
def test_cavity_stability_changes_at_the_fold(cavity):
    """Orbits between the Hopf point and the fold are unstable (one real multiplier > 1), orbits
    beyond the fold are stable (all multipliers inside the unit circle)."""
    m, th, br = cavity
    i = [p for p in br.special if p["kind"] == "fold"][0]["index"]
    assert all(not o.stable for o in br.orbits[1:i])
    after = br.orbits[i + 2:]
    assert len(after) >= 2 and all(o.stable for o in after)
    assert all(np.max(np.abs(o.multipliers)) < 1 for o in after)


@pytest.mark.slow
def test_cli_bifurcation_cavity_inlet(tmp_path, capsys):
    import json

    import xarray as xr
    from phonation_sweep.cli import main

    out = tmp_path / "c.nc"
    assert main(["bifurcation", "--set", "inlet=cavity", "--out", str(out), "--quiet", "--U0-min", "1.0",
                 "--U0-max", "2.0", "--max-orbits", "5", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["n_orbits"] == 5 and "hopf" in [p["kind"] for p in d["special_points"]]
    ds = xr.load_dataset(out)
    th = find_threshold(Model.from_params(get_preset("sidlof2005").with_overrides({"inlet": "cavity"})))
    assert abs(float(ds.U0.values[0]) / th.U0_crit - 1) < 5e-3
    assert float(ds.U0.values[-1]) < float(ds.U0.values[0])     # subcritical: bends back


@pytest.mark.slow
def test_cli_bifurcation_pressure_inlet_in_P_lung(tmp_path, capsys):
    """The pressure inlet continues in P_lung from its Hopf point, and the branch bends the way
    the first Lyapunov coefficient says (towards higher P_lung if l1 < 0)."""
    import json

    import xarray as xr
    from phonation_sweep.cli import main

    sets = ["--set", "inlet=pressure", "--set", "L_supra=680"]
    out = tmp_path / "p.nc"
    assert main(["bifurcation", *sets, "--out", str(out), "--quiet", "--P-lung-max", "3000",
                 "--max-orbits", "5", "--json"]) == 0
    capsys.readouterr()
    ds = xr.load_dataset(out)
    assert ds.attrs["param"] == "P_lung" and ds.P_lung.attrs["units"] == "Pa"
    th = find_threshold(Model.from_params(get_preset("sidlof2005").with_overrides(
        {"inlet": "pressure", "L_supra": 680.0})), P_lung_range=(10.0, 3000.0))
    P = ds.P_lung.values
    assert abs(P[0] / th.P_lung_crit - 1) < 5e-3 and abs(float(ds.F0.values[0]) / th.f_crit - 1) < 5e-3
    assert np.sign(P[-1] - P[0]) == -np.sign(th.lyapunov)
    assert main(["bifurcation", "--set", "inlet=cavity", "--out", str(out), "--quiet", "--P-lung-max", "900"]) == 2
    assert "P-lung" in capsys.readouterr().err


@pytest.mark.slow
def test_bifurcation_study_point_cavity_inlet(cavity):
    """The [bifurcation] study values with the cavity inlet: the smooth fold as U0_offset (the
    study's fast branch within 1e-5 of the careful branch's fold), the hysteresis width, and the stable orbit at a chosen U0 between two orbits of the branch beyond
    the fold (its amplitude lies between theirs)."""
    from phonation_sweep.sweeps.bifurcation_study import bifurcation_point, parse_bifurcation

    m, th, br = cavity
    fold = [p for p in br.special if p["kind"] == "fold"][0]
    lo, hi = sorted(br.orbits[fold["index"] + 1:], key=lambda o: o.value)[-2:]
    at = 0.5 * (lo.value + hi.value)
    out = bifurcation_point(m, parse_bifurcation({"at_U0": {"value": at, "unit": "m/s"}, "max_orbits": 20}),
                            threshold=th)
    assert out["bifurcation_status"] == "ok"
    # the study's fast branch (quasi-Newton, stopped after the fold) against the careful one (Newton)
    assert abs(out["U0_offset_fold"] / fold["value"] - 1) < 1e-5
    assert abs(out["hysteresis_width"] - (th.U0_crit - fold["value"])) < 1e-5 * th.U0_crit
    assert out["hysteresis_width"] == pytest.approx(th.U0_crit - out["U0_offset_fold"], rel=1e-12)
    assert out["stable_at"] == 1.0
    assert lo.measures["amplitude"] < out["amplitude_at"] < hi.measures["amplitude"]


@pytest.mark.slow
def test_quasi_newton_corrector_gives_newtons_orbit_with_fewer_integrations(model, branch):
    """The study's quasi-Newton corrector (Broyden updates of the last orbit's Jacobian) solves
    the same equations as Newton: from the same predictor it lands on the same orbit (to the
    shooting tolerance), with fewer integrations of a period."""
    from phonation_sweep.solvers.continuation import _pack, _tangent, _uscales, correct

    class Counting(OrbitProblem):
        calls = 0

        def flow(self, *a, **k):
            Counting.calls += 1
            return super().flow(*a, **k)

    prob = Counting(model)
    o = branch.orbits[5]
    S = _uscales(prob, branch.orbits[0].period, branch.orbits[0].value)
    tau = _tangent(o.jacobian, prob.scales(), S, _pack(o.y0, o.period, o.value, S)
                   - _pack(branch.orbits[4].y0, branch.orbits[4].period, branch.orbits[4].value, S))
    u_pred = _pack(o.y0, o.period, o.value, S) + 0.1 * tau
    got = {}
    for qn in (False, True):
        Counting.calls = 0
        orb, _ = correct(prob, u_pred, tau, S, J0=o.jacobian if qn else None)
        assert orb is not None
        got[qn] = (orb, Counting.calls)
    (a, na), (b, nb) = got[False], got[True]
    assert b.value == pytest.approx(a.value, rel=1e-7) and b.period == pytest.approx(a.period, rel=1e-7)
    assert np.max(np.abs((b.y0 - a.y0) / prob.scales())) < 1e-6
    assert np.allclose(b.multipliers, a.multipliers, atol=1e-4)
    assert nb < na


def test_problem_in_another_parameter_builds_its_models_as_from_params(model):
    # continuation in eta at a fixed U0: the model at each value is physics.perturbed's, which is
    # from_params' bit for bit (tests/test_perturbed_model.py) and keeps the channel geometry (eta
    # changes no geometry)
    prob = OrbitProblem(model, param="eta", U0=2.5)
    got, U0 = prob.at(2.1)
    ref = Model.from_params(model.params.with_overrides({"eta": 2.1}))
    assert U0 == 2.5 and got.params == ref.params and got.geometry is model.geometry
    for a, b in ((got.fl, ref.fl), (got.ct, ref.ct), (got.structure.K, ref.structure.K), (got.geometry.x, ref.geometry.x)):
        np.testing.assert_array_equal(a, b)
