"""physics/perturbed.py: a model with one parameter stepped is the model from_params builds for
that parameter set, array for array, for every continuous parameter and every inlet; a step out of
range is the same one-line ParameterError as with_overrides."""
import numpy as np
import pytest

from phonation_sweep.physics.model import Model
from phonation_sweep.physics.params import ParameterError
from phonation_sweep.physics.perturbed import GROUP, perturbed_model, perturbed_params
from phonation_sweep.physics.presets import get_preset
from phonation_sweep.solvers.sensitivity_common import CONTINUOUS, step_size


def _arrays(m):
    g, st = m.geometry, m.structure
    return {"fl": m.fl, "ct": m.ct, "aw": m.aw, "psub": np.array(m.static_psub_coef), "x": g.x,
            "a_rest": g.a_rest, "phi": g.phi, "Phi": g.Phi, "coef": g.coef, "M": st.M, "B": st.B, "K": st.K}


@pytest.mark.parametrize("inlet", ["flow", "cavity", "pressure"])
def test_same_arrays_as_from_params_for_every_continuous_parameter(inlet):
    params = get_preset("sidlof2005").with_overrides({"inlet": inlet, "kH_from_material": True})
    base = Model.from_params(params)
    for name in CONTINUOUS:
        x = float(params.get(name)) + 10 * step_size(params, name, 1e-3)
        ref = Model.from_params(params.with_overrides({name: x}))
        got = perturbed_model(base, name, x)
        assert got.params == ref.params and got.geometry.params == ref.geometry.params, name
        assert got.geometry.H0 == ref.geometry.H0 and got.structure.mass == ref.structure.mass, name
        assert [getattr(got.structure, k) for k in ("k1", "k2", "eps1", "eps2", "l")] == \
            [getattr(ref.structure, k) for k in ("k1", "k2", "eps1", "eps2", "l")], name
        for key, arr in _arrays(ref).items():
            np.testing.assert_array_equal(_arrays(got)[key], arr, err_msg=f"{name}: {key}")


def test_geometry_and_structure_are_reused_only_where_unchanged():
    base = Model.from_params(get_preset("sidlof2005"))
    eta = perturbed_model(base, "eta", 1.1 * base.params.fluid.eta)
    assert eta.geometry is base.geometry and eta.structure is base.structure
    f1 = perturbed_model(base, "f1", 1.01 * base.params.structure.f1)
    assert f1.geometry is base.geometry and f1.structure is not base.structure
    assert f1.structure.mass is base.structure.mass                     # springs only
    gap = perturbed_model(base, "gap", 1.01 * base.params.geometry.gap)
    assert gap.geometry is not base.geometry and gap.structure is base.structure
    h = perturbed_model(base, "h", 1.01 * base.params.geometry.h)
    assert h.geometry.x is base.geometry.x and h.geometry.params.h == h.params.geometry.h
    assert h.structure is not base.structure                             # the mass is per unit depth h


@pytest.mark.parametrize("name, value", [("eta", -1.0), ("f1", 0.0), ("gap", 1e-9), ("g_closure", 1.0),
                                         ("g_min", 1.0), ("L1_over_L", 2.0)])
def test_out_of_range_is_the_error_of_with_overrides(name, value):
    params = get_preset("sidlof2005")
    with pytest.raises(ParameterError) as ref:
        params.with_overrides({name: value})
    with pytest.raises(ParameterError) as got:
        perturbed_params(params, name, value)
    assert str(got.value) == str(ref.value) and "\n" not in str(got.value)


@pytest.mark.parametrize("inlet, in_stack", [("flow", False), ("flow", True), ("cavity", False)])
def test_pending_static_pressures_computed_together_are_those_of_from_params(inlet, in_stack):
    """perturbed_model(..., pending) + complete_static_psub (one compiled call for all, in their own
    stack or in one that holds them, whose coefficients are then set too): the same models as
    from_params, static_psub_coef included, bit for bit."""
    from phonation_sweep.physics.model_batch import stack
    from phonation_sweep.physics.perturbed import complete_static_psub
    params = get_preset("sidlof2005").with_overrides({"inlet": inlet})
    base = Model.from_params(params)
    pending, got, ref = [], [], []
    for name in CONTINUOUS:
        if name in ("E", "poisson"):
            continue
        x = float(params.get(name)) + 10 * step_size(params, name, 1e-3)
        got.append(perturbed_model(base, name, x, pending))
        ref.append(Model.from_params(params.with_overrides({name: x})))
    moves_flow = [n for n in CONTINUOUS if n not in ("E", "poisson") and GROUP[n] not in ("structure", "contact")]
    assert len(pending) == (len(moves_flow) if inlet == "flow" else 0)   # the airway inlets have none
    if in_stack:
        stacked = stack([base, *got])
        rows = [1 + next(i for i, g in enumerate(got) if g is m) for m in pending]
        complete_static_psub(pending, stacked, rows)
        np.testing.assert_array_equal(stacked[1], [m.static_psub_coef for m in [base, *got]])
    else:
        complete_static_psub(pending)
    assert not pending
    for g, r in zip(got, ref):
        assert g.static_psub_coef == r.static_psub_coef
        for key, arr in _arrays(r).items():
            np.testing.assert_array_equal(_arrays(g)[key], arr, err_msg=key)


def test_parameter_groups_have_no_post_init():
    """perturbed._replaced copies a group's fields with one changed instead of dataclasses.replace:
    the same object only while the groups' __init__ does nothing but assign the fields."""
    from dataclasses import replace
    from phonation_sweep.physics.perturbed import _replaced
    params = get_preset("sidlof2005")
    for group in ("geometry", "structure", "fluid", "contact", "numerics", "airways"):
        part = getattr(params, group)
        assert not hasattr(type(part), "__post_init__"), group
    assert not hasattr(type(params), "__post_init__")
    assert _replaced(params.fluid, "eta", 2.0) == replace(params.fluid, eta=2.0)
