"""The error-controlled integrator against fixed RK4 steps of dt = 5e-6 s (issue 17's accuracy goals):
F0 within 0.05 %, peak impact stress within 0.5 %, max glottal area within 0.2 %, SPL within 0.2 dB."""
import numpy as np
import pytest

from phonation_sweep.analysis.integrator_accuracy import CASES, compare, meets_goals
from phonation_sweep.physics.params import ParameterError
from phonation_sweep.physics.presets import get_preset

DEFAULT = get_preset("sidlof2005").numerics.rtol


def _check(case):
    (row,) = compare(case, (DEFAULT,))
    assert row["status"] == "ok"
    assert row["state"][0] == row["state"][1] == "periodic", row
    assert meets_goals(row), row
    return row


def test_flow_inlet_at_2_8_meets_the_accuracy_goals():
    row = _check(CASES[0])
    # the flow inlet impacts at 2.8 m/s: the stress error is a number, not n/a
    assert np.isfinite(row["peak_impact_stress"])


@pytest.mark.slow
@pytest.mark.parametrize("case", CASES[1:], ids=[c.name for c in CASES[1:]])
def test_airway_inlets_and_near_threshold_meet_the_accuracy_goals(case):
    _check(case)


@pytest.mark.parametrize("bad", [-1e-6, 0.1, float("nan")])
def test_rtol_out_of_range_is_one_clear_error(bad):
    with pytest.raises(ParameterError, match=r"rtol = .* out of range"):
        get_preset("sidlof2005").with_overrides({"rtol": bad})


def _integrate_from_rest(overrides, drive, T):
    """(model, what ``adaptive.integrate_adaptive`` returns) for a run of T s from rest, as ``simulate``
    calls it (one call, no segments)."""
    from phonation_sweep.physics.geometry import throat
    from phonation_sweep.physics.model import Model
    from phonation_sweep.solvers.adaptive import error_scales, integrate_adaptive, step_memory
    from phonation_sweep.solvers.simulate import H_MAX_PERIODS

    model = Model.from_params(get_preset("sidlof2005").with_overrides(overrides))
    p, geo = model.params, model.geometry
    gc = p.numerics.g_closure if model.inlet == "flow" else p.airways.g_min
    ps2, ps1 = model.static_psub_coef
    return model, integrate_adaptive(
        np.zeros(model.n_state), np.zeros(2), 1 if throat(0.0, 0.0, geo.coef)[0] > gc else 0, 0.0, T, T,
        p.numerics.dt, 0, step_memory(p.numerics.dt), drive, 0.0, model.flow_factor, ps2, ps1, gc, p.numerics.event_tol,
        p.numerics.rtol, error_scales(model), H_MAX_PERIODS / p.structure.f1, 2.0, 20 * geo.H0, model.kernel_args(),
        geo.x.size, p.airways.tau_fraction, p.airways.gap_fraction)


def test_rosenbrock_w_jacobians_are_rank_one_and_reused():
    """The cavity's Rosenbrock-W steps (``adaptive``: the Q_in column differenced, rescaled for up to
    J_KEEP further steps) take fewer Jacobian evaluations than steps, and at least one per
    J_KEEP + 1 of them (a closing step's J costs two: the rate at the predicted end and the column)."""
    from phonation_sweep.solvers.adaptive import J_KEEP

    _, r = _integrate_from_rest({"inlet": "cavity", "V_sub": 5e-5}, 2.8, 0.05)
    stats = r[15]
    assert r[11] == 0 and stats[2] > 50
    assert stats[2] / (J_KEEP + 1) <= stats[4] < stats[2]
    assert 0 < stats[5] < stats[3] - stats[4]       # the samples' evaluations, a small share


def test_extrapolation_test_accepts_a_smooth_stretch_and_refuses_a_kink():
    """``sample_diagnostics.extrapolation_agrees``: exact for a quadratic in every column, within
    HIST_TOL for a sinusoid sampled 40 steps a period, refused across a kink (|t| at 0) and when
    a single column jumps."""
    from phonation_sweep.solvers.adaptive import HIST_TOL
    from phonation_sweep.solvers.sample_diagnostics import extrapolation_agrees

    def rows(f, ts):
        return [np.array([f(t) * (1 + c) for c in range(14)]) for t in ts]

    ts = (0.0, 1.0, 2.0, 3.0)
    assert extrapolation_agrees(*ts[:3], *rows(lambda t: 2 + t - 0.3 * t * t, ts[:3]), ts[3],
                                rows(lambda t: 2 + t - 0.3 * t * t, ts[3:])[0], 1e-12)
    h = 2 * np.pi / 40
    sin = [np.sin(1.0 + h * t) for t in ts]
    d = [np.full(14, v) for v in sin]
    assert extrapolation_agrees(*ts[:3], *d[:3], ts[3], d[3], HIST_TOL)
    assert not extrapolation_agrees(-3.0, -2.0, -1.0, *rows(abs, (-3, -2, -1)), 1.0, rows(abs, (1,))[0], HIST_TOL)
    jump = d[3].copy()
    jump[7] *= 1.1
    assert not extrapolation_agrees(*ts[:3], *d[:3], ts[3], jump, HIST_TOL)


@pytest.mark.parametrize("overrides,drive", [({}, 2.8), ({"inlet": "cavity", "V_sub": 5e-5}, 2.8)],
                         ids=["flow", "cavity"])
def test_interpolated_sample_diagnostics_agree_with_a_fresh_evaluation(overrides, drive):
    """Most samples of the error-controlled run take their diagnostics from a cubic through exact
    ones at step starts and ends (``adaptive.py``): out of contact, at 99 % of the samples every
    column is within 1e-3 of its range of a fresh evaluation at the stored (t, y, phase), and
    everywhere within 1e-2; the gap and x_min are exact (from the state); many samples are
    interpolated, not evaluated (else the test checks nothing)."""
    from phonation_sweep.solvers.simulate import diagnostics

    model, r = _integrate_from_rest(overrides, drive, 0.1)
    ps2, ps1, geo = *model.static_psub_coef, model.geometry
    ts, ys, ph, n, status, dg = r[0], r[1], r[3], r[4], r[11], r[13]
    assert status == 0
    fresh = diagnostics(ts[:n], ys[:n], ph[:n], drive, 0.0, model.flow_factor, ps2, ps1, model.kernel_args(),
                        geo.x.size)
    d = np.abs(dg[:n] - fresh)
    assert np.array_equal(d[:, :2], np.zeros((n, 2)))
    out = fresh[:, 8] == 0.0                     # no contact force
    rng = np.max(np.abs(fresh), axis=0)
    rel = d[out] / np.where(rng > 0, rng, 1.0)
    assert np.mean(np.all(d[out] == 0, axis=1)) < 0.5       # interpolated samples
    assert np.all(np.percentile(rel, 99, axis=0) < 1e-3), np.percentile(rel, 99, axis=0)
    assert np.all(rel.max(axis=0) < 1e-2), rel.max(axis=0)


def test_predictive_controller_foresees_shrinking_steps_and_rejects_few():
    """Gustafsson's controller (``adaptive._controller``): after a shrinking step whose error grew
    (towards closure) it proposes less than the elementary factor 0.9 en^-1/5, never more; at most 1
    after a rejection.  On the flow inlet at 2.8 m/s (impacts, closures) fewer than 10 % of the steps
    are rejected (the former PI control: 22 %, rejected about once a step towards each closure)."""
    from phonation_sweep.physics.model import Model
    from phonation_sweep.solvers.adaptive import _controller
    from phonation_sweep.solvers.simulate import simulate

    elementary = 0.9 * 0.5 ** -0.2
    assert _controller(0.5, 0.7e-5, 1e-5, 0.2, False, 5) < 0.8 * elementary
    assert _controller(0.5, 1.3e-5, 1e-5, 0.7, False, 5) == pytest.approx(elementary)
    assert _controller(0.5, 1e-5, 0.0, 1.0, False, 5) == pytest.approx(elementary)
    assert _controller(0.01, 1e-5, 0.0, 1.0, True, 5) == 1.0
    ds = simulate(Model.from_params(get_preset("sidlof2005")), 2.8, 0.3)
    assert ds.attrs["n_impacts"] > 20
    assert ds.attrs["n_steps_rejected"] < 0.1 * ds.attrs["n_steps_accepted"]
