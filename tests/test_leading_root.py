"""The characteristic quartic's leading root (solvers/leading_root.py) against LAPACK's eigvals."""
import numpy as np

from phonation_sweep.physics.model import D_SIZE, Model
from phonation_sweep.physics.presets import get_preset
from phonation_sweep.solvers.equilibrium import _scales, static_equilibrium
from phonation_sweep.solvers.leading_root import leading_root
from phonation_sweep.solvers.threshold_search import ANALYTIC, _jacobian


def _state_matrix(A, B):
    J = np.zeros((4, 4))
    J[0, 2] = J[1, 3] = 1.0
    J[2:, :2], J[2:, 2:] = A, B
    return J


def _agrees(J, rel):
    lam = np.linalg.eigvals(J)
    k = np.argmax(lam.real)
    s, w, ok = leading_root(J)
    if not ok:          # the check refused: the caller then uses eigvals (allowed, but must be rare)
        return False
    scale = np.abs(lam).max()
    assert abs(s - lam[k].real) <= rel * scale and abs(w - abs(lam[k].imag)) <= rel * scale, (J, s, w, lam)
    return True


def test_random_two_mode_state_matrices():
    # two underdamped modes (100 Hz - 3 kHz) with couplings from weak to dominant, damping from
    # none to overdamped: complex pairs, real roots, crossings of the imaginary axis
    rng = np.random.default_rng(17)
    ok = 0
    for _ in range(3000):
        w1, w2 = 2 * np.pi * rng.uniform(100, 3000, 2)
        A = np.diag([-w1 ** 2, -w2 ** 2]) + rng.normal(size=(2, 2)) * rng.choice([1e3, 1e5, 1e6, 1e7])
        B = np.diag(-rng.uniform(0, 200, 2)) + rng.normal(size=(2, 2)) * rng.choice([1, 10, 100, 1000])
        ok += _agrees(_state_matrix(A, B), 1e-11)
    assert ok >= 2990


def test_double_roots_and_special_cases():
    w = 2 * np.pi * 300
    cases = [(np.diag([-w * w, -w * w]), np.zeros((2, 2))),              # two equal undamped modes
             (np.diag([-w * w, -w * w]), np.diag([-10.0, -10.0])),        # equal damped modes
             (np.diag([-w * w, -4 * w * w]), np.zeros((2, 2))),           # biquadratic
             (np.array([[-w * w, w * w], [-w * w, -w * w]]), np.zeros((2, 2))),    # coupled-mode flutter
             (np.diag([w * w, -w * w]), np.diag([-5.0, -5.0])),           # a real positive root (divergence)
             (np.zeros((2, 2)), np.diag([-1.0, -2.0]))]                   # roots at zero
    answered = 0
    for A, B in cases:
        J = _state_matrix(A, B)
        s, w_, ok = leading_root(J)
        answered += ok
        if ok:      # where it answers, near a multiple root to the root's conditioning (sqrt of rounding)
            lam = np.linalg.eigvals(J)
            scale = max(np.abs(lam).max(), 1.0)
            assert abs(s - lam.real.max()) <= 1e-6 * scale
            # equal real parts (undamped modes): the frequency of one of them
            tied = lam[lam.real >= lam.real.max() - 1e-6 * scale]
            assert np.min(np.abs(w_ - np.abs(tied.imag))) <= 1e-6 * scale
    assert answered >= 4      # measured: all but the damped double root (refused by the check)


def test_model_state_matrices():
    # the analytic state matrix of the preset about its equilibrium, across U0 and eta
    base = get_preset("sidlof2005")
    for eta in (1.2, 2.0, 3.5):
        model = Model.from_params(base.with_overrides({"eta": eta}))
        sc = _scales(model)
        n = model.geometry.x.shape[0]
        res, Hbuf, pbuf = np.zeros(D_SIZE), np.empty(n), np.empty((4, n))
        for U in np.linspace(0.1, 3.0, 8):
            V = static_equilibrium(model, U)
            J = _jacobian(U, V[0], V[1], model.flow_factor, sc, model.kernel_args(), res, Hbuf, pbuf, ANALYTIC)
            assert _agrees(J, 1e-11)
