"""The analytic Jacobian of the flow inlet's right-hand side (physics/jacobian.py) against central
differences of ``Model.rate``: open glottis at and off the static equilibrium (velocities too),
near closure, closed (with the static pressure), in contact under each contact law, several
eta and gap.  Central differences with a step of 1e-5 of the state's scales are good to about
1e-7 of a column here (measured over step sizes 1e-4 to 1e-6); the tolerance is 1e-5."""
import numpy as np
import pytest

from phonation_sweep.physics.jacobian import state_jacobian
from phonation_sweep.physics.model import Model
from phonation_sweep.solvers.equilibrium import _scales, static_equilibrium


def _central(model, y, U0, sc, rel=1e-5):
    J = np.empty((4, 4))
    for j in range(4):
        e = np.zeros(4)
        e[j] = rel * sc[j]
        J[:, j] = (model.rate(y + e, U0) - model.rate(y - e, U0)) / (2 * e[j])
    return J


def _agrees(model, y, U0, sc, tol=1e-5):
    dy, J = state_jacobian(model, y, U0)
    assert np.array_equal(dy, model.rate(y, U0))      # the rate is Model.rate's, bit for bit
    Jc = _central(model, y, U0, sc)
    # per column: relative to the column's largest entry (the rows mix rotation and lift)
    err = np.abs(J - Jc) / (np.abs(Jc).max(axis=0) + 1e-300)
    assert err.max() <= tol, (y, J, Jc)
    return J


@pytest.mark.parametrize("eta", [1.2, 2.5, 4.5])
@pytest.mark.parametrize("gap", [0.08e-3, 0.25e-3, 0.6e-3])
def test_open_glottis_at_and_off_the_equilibrium(preset, eta, gap):
    model = Model.from_params(preset.with_overrides({"eta": eta, "gap": gap}))
    sc = _scales(model)
    rng = np.random.default_rng(17)
    checked = 0
    for U0 in (0.6, 1.8):
        V = static_equilibrium(model, U0)
        if V is None:
            continue
        y0 = np.r_[V, 0.0, 0.0]
        J = _agrees(model, y0, U0, sc)
        assert J[0, 2] == 1.0 and J[1, 3] == 1.0 and J[0, 0] == 0.0
        for _ in range(4):      # displaced and moving: the velocity columns' V' terms
            y = y0 + rng.normal(size=4) * np.r_[0.05, 0.05, 0.3, 0.3] * sc
            if model.loads(y, U0)["open"]:
                _agrees(model, y, U0, sc)
                checked += 1
    assert checked >= 4


def test_near_closure_and_closed_with_the_static_pressure(preset):
    model = Model.from_params(preset.with_overrides({"closed_static_pressure": True}))
    sc = _scales(model)
    gc = model.params.numerics.g_closure
    g0 = model.params.geometry.gap
    for g in (1.5 * gc, 1.05 * gc, 0.5 * gc):       # lift the fold towards the midline
        y = np.array([0.01 * sc[0], g0 - g, 0.2 * sc[2], -0.3 * sc[3]])
        ld = model.loads(y, 2.0)
        assert ld["open"] == (g > gc)
        J = _agrees(model, y, 2.0, sc)
        if g < gc:      # closed: the static pressure moves with the throat, so V1 enters
            assert J[2, 0] != -np.linalg.solve(model.structure.M, model.structure.K)[0, 0]


@pytest.mark.parametrize("law", ["hertz_sphere", "hertz_cylinder", "collision_spring"])
def test_in_contact_under_each_contact_law(preset, law):
    model = Model.from_params(preset.with_overrides({"contact_law": law}))
    sc = _scales(model)
    g0 = model.params.geometry.gap
    for pen in (0.02e-3, 0.1e-3):
        y = np.array([0.2 * sc[0], g0 + pen, 0.1 * sc[2], 0.1 * sc[3]])
        assert model.loads(y, 2.0)["F_contact"] > 0
        J = _agrees(model, y, 2.0, sc)
        # the contact stiffens the lift: d(V2'')/dV2 below the structure's own -K/M
        free = -np.linalg.solve(model.structure.M, model.structure.K)
        assert J[3, 1] < free[1, 1]


def test_not_derived_where_the_flow_has_other_terms(preset):
    for over in ({"viscous": "laplacian"}, {"R_supra": 1e6}, {"inlet": "pressure"}):
        model = Model.from_params(preset.with_overrides(over))
        y = np.zeros(model.n_state)
        if model.n_state > 4:
            y[4] = 1e-3
        drive = 400.0 if over.get("inlet") == "pressure" else 2.0
        assert state_jacobian(model, y, drive)[1] is None
