"""physics/model_batch.py: many models' rates in one compiled call are, row for row, the numbers of
Model.steady_rate (rate and P_sub) and Model.rates, bit for bit, for every inlet, models with other
grids (L, L0_over_L: other lengths) and states open and near closure."""
import numpy as np
import pytest

from phonation_sweep.physics.model import Model
from phonation_sweep.physics.model_batch import stack, steady_rates
from phonation_sweep.physics.perturbed import perturbed_model
from phonation_sweep.physics.presets import get_preset
from phonation_sweep.solvers.sensitivity_common import applicable_names, step_size


@pytest.mark.parametrize("inlet", ["flow", "cavity", "pressure"])
def test_rows_are_the_rates_of_one_call_per_model(inlet):
    params = get_preset("sidlof2005").with_overrides({"inlet": inlet})
    base = Model.from_params(params)
    models = [base] + [perturbed_model(base, n, float(params.get(n)) + 30 * step_size(params, n, 1e-3))
                       for n in applicable_names(params)]
    assert len({m.geometry.x.shape[0] for m in models}) > 1         # grids of other lengths (padding)
    rng = np.random.default_rng(3)
    k = 120
    index = rng.integers(0, len(models), k)
    Y = np.zeros((k, base.n_state))
    Y[:, 0], Y[:, 1] = rng.normal(0, 0.01, k), rng.normal(0, 1e-4, k)     # some rows close the glottis
    Y[:, 2:4] = rng.normal(0, 1.0, (k, 2))
    if base.n_state > 4:
        Y[:, 4] = rng.uniform(0, 1e-3, k)
    if base.n_state > 5:
        Y[:, 5] = rng.uniform(0, 500, k)
    drive = rng.uniform(100, 800, k) if inlet == "pressure" else rng.uniform(0.5, 3.0, k)
    dy, psub = steady_rates(stack(models), index, Y, drive)
    for i in range(k):
        m = models[index[i]]
        rate, P_sub = m.steady_rate(Y[i], drive[i])
        np.testing.assert_array_equal(dy[i], rate)
        assert psub[i] == P_sub
        np.testing.assert_array_equal(dy[i], m.rate(Y[i], drive[i], phase=1))
    for phase in (-1, 0):
        dy_phase = steady_rates(stack(models), index, Y, drive, phase=phase)[0]
        for i in range(0, k, 7):
            np.testing.assert_array_equal(dy_phase[i], models[index[i]].rate(Y[i], drive[i], phase=phase))
    # Model.rates is evaluate_rows's case of one model (model._stack_one): k rows, one call, the numbers of
    # k calls of Model.rate
    for phase in (-1, 0, 1):
        rows = Y[index == 0]
        many = base.rates(rows, drive[0], phase=phase)
        for i in range(rows.shape[0]):
            np.testing.assert_array_equal(many[i], base.rate(rows[i], drive[0], phase=phase))
