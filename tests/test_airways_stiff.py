"""The linearly implicit (Rosenbrock-W) steps of the airway inlets near closure (docs/airways.md,
stiffness): they converge to the RK4 run whose sub-steps resolve the relaxation time of Q_in."""
import numpy as np
import pytest

from phonation_sweep.solvers.simulate import simulate

CAVITY = {"inlet": "cavity", "V_sub": 5e-5}


@pytest.mark.slow
def test_stiff_steps_converge_to_the_resolved_relaxation(preset):
    """Ten closures of the cavity inlet from rest: the gap and Q_in of the default scheme differ
    from the sub-stepped RK4 reference (sub-steps of tau / 2, dt = 10 us) by less than half as
    much at dt = 10 us as at 20 us (the scheme is of order 3 in its step; a wrong coefficient or
    a stale Jacobian would stall this), and the stiff steps are taken (the schemes differ).  These
    are the fixed steps (rtol = 0); the error-controlled default, whose Rosenbrock-W steps are
    those of the same scheme but twice as long near closure (``adaptive.GAP_GAIN``; order 3: about
    4 x the error over a closure), is within 4 x the difference of the fixed step of 20 us (measured:
    2.9 x in the gap, 3.3 x in Q_in, both below 5e-4 of their range)."""
    T = 0.12
    ref = simulate(preset.with_overrides({**CAVITY, "gap_fraction": 0.0, "tau_fraction": 0.5, "dt": 1e-5,
                                          "rtol": 0.0}), 2.8, T)
    assert ref.attrs["status"] == "ok" and ref.attrs["n_impacts"] >= 8
    err = {}
    for dt in (2e-5, 1e-5, None):
        ds = simulate(preset.with_overrides({**CAVITY, "dt": dt or 2e-5, "rtol": 0.0 if dt else preset.numerics.rtol}),
                      2.8, T)
        assert ds.attrs["status"] == "ok" and ds.attrs["n_impacts"] == ref.attrs["n_impacts"]
        r = ref.interp(time=ds.time.values)
        err[dt] = [np.max(np.abs(ds[v].values - r[v].values)) / np.max(np.abs(r[v].values))
                   for v in ("gap", "Q_in")]
    for k in range(2):
        assert 0 < err[1e-5][k] < 0.5 * err[2e-5][k]
        assert err[None][k] < 4 * err[2e-5][k]


def test_embedded_weights_of_ros34pw2_are_of_order_2_and_the_estimate_is_live():
    """The error estimate of the error-controlled Rosenbrock-W steps (``stiff_step.w_error``): the
    embedded weights b_hat meet the W-method conditions of order 2 for any J (sum b = 1,
    sum b alpha = 1/2, sum b gamma = -gamma with alpha_i, gamma_i the row sums), the main weights b
    also those of order 3 that involve alpha alone (sum b alpha^2 = 1/3), b_hat not (so b - b_hat,
    the estimate, is of order 3)."""
    from phonation_sweep.solvers import stiff_step as s

    alpha = np.array([0.0, s.A21, s.A31 + s.A32, s.A41 + s.A42 + s.A43])
    gam = np.array([0.0, s.G21, s.G31 + s.G32, s.G41 + s.G42 + s.G43])
    b = np.array([s.B1, s.B2, s.B3, s.B4])
    bh = np.array([s.BH1, s.BH2, s.BH3, s.BH4])
    for w in (b, bh):
        assert w.sum() == pytest.approx(1.0, abs=1e-14)
        assert w @ alpha == pytest.approx(0.5, abs=1e-14)
        assert w @ gam == pytest.approx(-s.GAMMA, abs=1e-14)
    assert b @ alpha**2 == pytest.approx(1 / 3, abs=1e-14)
    assert abs(bh @ alpha**2 - 1 / 3) > 1e-2
    K = np.vstack([np.eye(3), np.zeros(3)])
    err = np.empty(3)
    s.w_error(K, err)
    assert np.allclose(err, (b - bh)[:3])
