"""The fast threshold search (solvers/threshold_search.py) against the reference scan + bisection.

Issue 17's accuracy rule: U0_crit within 0.05 % wherever both are finite and the kind agreeing
at >= 99.5 % of points.  The fast search replays the reference's bisection, so U0_crit should
in fact agree to a fraction of ``tol``, and at a fold of the static branch it reports the fold
itself, which the reference's bisection brackets; the slow test runs the full 50 x 50 eta x gap
grid.
"""
import numpy as np
import pytest

from phonation_sweep.physics.model import D_SIZE, Model
from phonation_sweep.physics.params import ParameterError
from phonation_sweep.physics.presets import get_preset
from phonation_sweep.solvers.equilibrium import _equilibrium, _equilibrium_broyden, _equilibrium_exact, _scales
from phonation_sweep.solvers.threshold import find_threshold
from phonation_sweep.solvers.threshold_search import ANALYTIC, CENTRAL, _jacobian


def _both(eta_values, gap_values, **kw):
    base = get_preset("sidlof2005")
    out = []
    for eta in eta_values:
        for gap in gap_values:
            model = Model.from_params(base.with_overrides({"eta": float(eta), "gap": float(gap)}))
            out.append((find_threshold(model, search="reference", criticality="none", **kw),
                        find_threshold(model, criticality="none", **kw)))
    return out


def _is_fold(res):
    return res.kind == "divergence" and "folds" in res.message


def _check(pairs, tol):
    rel = [abs(f.U0_crit / r.U0_crit - 1) for r, f in pairs if np.isfinite(r.U0_crit) and np.isfinite(f.U0_crit)]
    both = [(r, f) for r, f in pairs if np.isfinite(r.U0_crit) and np.isfinite(f.U0_crit)]
    absdiff = [abs(f.U0_crit - r.U0_crit) for r, f in both if not (_is_fold(f) and _is_fold(r))]
    kinds = np.mean([(r.kind, r.status) == (f.kind, f.status) for r, f in pairs])
    assert max(rel) <= 5e-4
    # the replayed bisection: the same midpoint, or where the root sits at a lattice point or
    # crosses twice inside the interval, a neighbouring one (two final intervals of width <= tol)
    assert max(absdiff, default=0.0) <= 2 * tol + 1e-12
    # a fold: the fast search reports the fold itself; the reference's midpoint lies at most tol/2
    # above it (its last converged midpoint is below the fold) and below it by tol/2 plus the last
    # stretch where rounding keeps its Newton from converging (measured: 2.2e-4 m/s at tol 1e-4
    # on the 50 x 50 grid); where the fold's check sent the search back to the bisection, the
    # replay's two intervals as above
    for r, f in both:
        if _is_fold(f) and _is_fold(r):
            d = r.U0_crit - f.U0_crit
            assert -3 * tol <= d <= 0.5 * tol + 1e-12 or abs(d) <= 2 * tol + 1e-12
    assert kinds >= 0.995
    assert all(np.isfinite(r.U0_crit) == np.isfinite(f.U0_crit) for r, f in pairs)
    return rel, kinds


def test_fast_search_agrees_with_reference_on_a_small_grid():
    # gaps from closure-divergence (0.05 mm) to flutter at high U0 (0.8 mm)
    pairs = _both(np.linspace(1.1, 5.0, 4), np.geomspace(0.05e-3, 0.8e-3, 5))
    rel, kinds = _check(pairs, 1e-4)
    assert {r.kind for r, _ in pairs} >= {"flutter", "divergence"}    # both kinds exercised
    # most points: the very same midpoint of the very same bisection
    assert np.mean(np.array(rel) == 0.0) >= 0.8
    for r, f in pairs:
        if r.kind == "flutter" and f.U0_crit == r.U0_crit:
            # V to 1e-12; the state matrix analytic against central differences (1e-5)
            assert f.f_crit == pytest.approx(r.f_crit, rel=5e-6)   # measured: <= 1.1e-6
            assert f.P_sub_crit == pytest.approx(r.P_sub_crit, rel=1e-7)


def test_a_fold_is_located_where_the_static_branch_turns():
    # a divergence point of the small grid: an equilibrium (a root to rounding) just below the fold
    # reported, none just above it; the fast search's U0_crit is that fold
    model = Model.from_params(get_preset("sidlof2005").with_overrides({"eta": 5.0, "gap": 0.4e-3}))
    r = find_threshold(model, criticality="none")
    assert _is_fold(r)
    sc, m = _scales(model), model.kernel_args()
    n = model.geometry.x.shape[0]
    res, Hbuf, pbuf, J = np.zeros(D_SIZE), np.empty(n), np.empty((4, n)), np.empty((4, 4))
    for dU, found in ((-1e-6, True), (-1e-4, True), (1e-6, False), (1e-4, False)):
        V1, V2, code = _equilibrium_exact(r.U0_crit + dU, *r.V_eq, model.flow_factor, sc[0], sc[1], m, res, Hbuf,
                                          pbuf, J, 1e-9)
        assert (code == 0) == found, dU
        if found:
            assert np.hypot(*model.rate(np.array([V1, V2, 0.0, 0.0]), r.U0_crit + dU, phase=1)[2:]) < 1e-6
    ref = find_threshold(model, criticality="none", search="reference")
    assert -3e-4 <= ref.U0_crit - r.U0_crit <= 0.5e-4 + 1e-12


def test_fast_search_with_a_coarse_tolerance_and_scan_step():
    pairs = _both([1.5, 3.0], [0.2e-3, 0.4e-3], tol=1e-3, scan_step=0.25)
    _check(pairs, 1e-3)


def _kernel_arrays():
    """The preset's model, scales, kernel arguments and work arrays for calling the equilibria."""
    model = Model.from_params(get_preset("sidlof2005"))
    n = model.geometry.x.shape[0]
    return model, _scales(model), model.kernel_args(), np.zeros(D_SIZE), np.empty(n), np.empty((4, n))


def test_broyden_equilibrium_equals_newton():
    model, sc, m, res, Hbuf, pbuf = _kernel_arrays()
    V1, V2, code = _equilibrium(1.9, 0.0, 0.0, model.flow_factor, sc[0], sc[1], m, res, Hbuf, pbuf)
    assert code == 0
    J2 = _jacobian(1.9, V1, V2, model.flow_factor, sc, m, res, Hbuf, pbuf)[2:4, 0:2].copy()
    for U in (1.95, 2.1, 2.4):      # the matrix from 1.9 m/s, updated by Broyden
        W = _equilibrium(U, V1, V2, model.flow_factor, sc[0], sc[1], m, res, Hbuf, pbuf)
        B = _equilibrium_broyden(U, V1, V2, model.flow_factor, sc[0], sc[1], m, res, Hbuf, pbuf, J2.copy(),
                                 np.empty((4, 4)), False)
        assert W[2] == B[2] == 0
        assert abs(W[0] - B[0]) <= 1e-10 * sc[0] and abs(W[1] - B[1]) <= 1e-10 * sc[1]


def test_newton_with_the_analytic_jacobian_equals_newton():
    # _equilibrium_exact: the reference's Newton with the analytic 2x2 block; the state matrix it
    # leaves (at its last iterate) is the analytic one at the returned point, and central
    # differences (the reference's state matrix) agree with it
    model, sc, m, res, Hbuf, pbuf = _kernel_arrays()
    for U, start in ((0.5, (0.0, 0.0)), (1.9, (0.0, 0.0)), (2.2, (0.0, 0.0))):
        W = _equilibrium(U, *start, model.flow_factor, sc[0], sc[1], m, res, Hbuf, pbuf)
        J = np.empty((4, 4))
        E = _equilibrium_exact(U, *start, model.flow_factor, sc[0], sc[1], m, res, Hbuf, pbuf, J, 1e-12)
        assert W[2] == E[2] == 0
        assert abs(W[0] - E[0]) <= 1e-10 * sc[0] and abs(W[1] - E[1]) <= 1e-10 * sc[1]
        Ja = _jacobian(U, E[0], E[1], model.flow_factor, sc, m, res, Hbuf, pbuf, ANALYTIC)
        Jc = _jacobian(U, E[0], E[1], model.flow_factor, sc, m, res, Hbuf, pbuf, CENTRAL)
        scale = np.abs(Jc).max(axis=0)
        assert np.all(np.abs(J - Ja) <= 1e-8 * scale)     # 1e-12 of the scales away
        assert np.all(np.abs(Ja - Jc) <= 1e-6 * scale)


def test_unknown_search_is_one_clear_error():
    with pytest.raises(ParameterError, match="search = 'bogus'.*fast, reference"):
        find_threshold(get_preset("sidlof2005"), search="bogus")


@pytest.mark.slow
def test_fast_search_agrees_with_reference_on_the_50x50_grid():
    pairs = _both(np.linspace(1.1, 5.0, 50), np.geomspace(0.05e-3, 0.8e-3, 50))
    _check(pairs, 1e-4)


def test_batched_rates_equal_one_call_per_state():
    # Model.rates (the Lyapunov coefficient's stencil in one compiled call) is bitwise Model.rate
    for inlet in ("flow", "cavity", "pressure"):
        model = Model.from_params(get_preset("sidlof2005").with_overrides({"inlet": inlet}))
        rng = np.random.default_rng(1)
        Y = np.zeros((5, model.n_state))
        Y[:, :4] = rng.normal(scale=1e-2, size=(5, 4)) * _scales(model)
        if inlet != "flow":
            Y[:, 4] = 1e-3
        if inlet == "cavity":
            Y[:, 5] = 300.0
        drive = 400.0 if inlet == "pressure" else 2.0
        rows = model.rates(Y, drive, phase=1)
        for y, r in zip(Y, rows):
            assert np.array_equal(r, model.rate(y, drive, phase=1))


def test_lyapunov_coefficient_does_not_depend_on_the_stencil_step():
    # l1 from central differences of the batched stencil (Model.rates, row by row Model.rate: above)
    # is the derivatives' value, not a step artefact: doubling or halving the step h (a fraction of
    # 1 % of the state scales) moves it by less than 3e-4 of itself (3e-5 for h = 1, 1.3e-4 for
    # h = 1/4, where rounding starts to show: 2e-3 at h = 1/8).  Its sign is checked against the continued branch's bend in
    # tests/test_orbits.py and against ramps in tests/test_threshold.py.
    from phonation_sweep.solvers.lyapunov import first_lyapunov_coefficient

    model = Model.from_params(get_preset("sidlof2005"))
    r = find_threshold(model, criticality="none", mode=False)
    V = np.array(r.V_eq)
    l1 = first_lyapunov_coefficient(model, r.U0_crit, V)
    assert np.isfinite(l1) and l1 > 0
    for h in (1.0, 0.25):
        assert first_lyapunov_coefficient(model, r.U0_crit, V, h=h) == pytest.approx(l1, rel=3e-4), h


def test_sweep_shortcuts_give_the_same_numbers():
    """ThresholdResult.to_dict without asdict and Model.steady_rate's P_sub without loads' dict."""
    import dataclasses

    model = Model.from_params(get_preset("sidlof2005"))
    res = find_threshold(model, criticality="none", mode=False)
    d = dataclasses.asdict(res)
    d.update(U0_range=list(res.U0_range), P_lung_range=list(res.P_lung_range), V_eq=list(res.V_eq))
    assert res.to_dict() == d
    y = np.array([*res.V_eq, 0.0, 0.0])
    assert model.steady_rate(y, res.U0_crit)[1] == model.loads(y, res.U0_crit, phase=1, frozen=True)["P_sub"]
    assert res.P_sub_crit == model.loads(y, res.U0_crit, phase=1, frozen=True)["P_sub"]
