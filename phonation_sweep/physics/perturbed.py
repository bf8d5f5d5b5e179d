"""A model with one continuous parameter changed, built from the parts of a model that it keeps.

``perturbed_model(model, name, value)`` is ``Model.from_params(model.params.with_overrides({name:
value}))`` (the same arrays, bit for bit: ``tests/test_perturbed_model.py`` compares them for every
continuous parameter), for the many nearby parameter sets of a finite difference
(``solvers/sensitivity.py``).  It saves what such a step does not change: only the changed group
(geometry, structure, fluid, ...) is validated again, with the checks across groups (``gap``
against ``g_closure`` and ``g_min``) only for a step of one of these three; the channel geometry is
built again only for a geometry parameter that its build reads, the structure only for a geometry
parameter that its build reads or for rho_tissue, and for f1, f2, df1, df2, l_over_L only its
springs and damping on the model's own mass properties; the others (eta, nu, rho, kH, the airways ...) reuse
the model's own, and a structure or contact parameter also the steady pressure coefficients of the
flow at rest (``Model.static_psub_coef``).  Which fields a build reads is listed here
(``CHANNEL_UNREAD``, ``STRUCTURE_UNREAD``, ``SPRINGS_ONLY``): the test's comparison with
``from_params`` fails if a build starts reading one of them.  Out of range: the same one-line
ParameterError as ``with_overrides``.  A caller building many models passes ``pending``: the steady
pressures at rest of those that need them (two kernel calls each in ``Model.assemble``) are then
computed for all of them in one compiled call (``complete_static_psub``, the same numbers).
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from .model import Model, _geometry, _structure, static_psub_coefficients
from .model_batch import restack_static_psub, stack, steady_rates
from .params import ModelParams
from .structure import Structure

#: flat parameter name -> its group (ModelParams.names(), computed once)
GROUP = ModelParams.names()
#: the parameters that ModelParams.check_across checks against each other (keep in step with it)
CROSS_CHECKED = ("gap", "g_closure", "g_min")
#: numerics fields that shape the channel grid (a new geometry)
GRID = ("n_body", "throat_refine")
#: geometry fields that ChannelGeometry.build does not read (the channel's arrays stay; only its
#: ``params`` is the new one)
CHANNEL_UNREAD = ("h", "l_over_L")
#: geometry fields that Structure.build does not read (the structure stays)
STRUCTURE_UNREAD = ("gap", "L0_over_L", "L2_over_L")
#: fields that change the springs and damping but not the mass properties (l: the springs' spacing)
SPRINGS_ONLY = ("f1", "f2", "df1", "df2", "l_over_L")


def perturbed_params(params: ModelParams, name: str, value: float) -> ModelParams:
    """``params.with_overrides({name: float(value)})`` for a validated ``params`` and a float field:
    only what the change can break is validated again (module docstring)."""
    group = GROUP.get(name)
    if group is None or not isinstance(getattr(getattr(params, group), name), float):
        return params.with_overrides({name: value})
    part = _replaced(getattr(params, group), name, float(value))
    part.validate()
    new = _replaced(params, group, part)
    if name in CROSS_CHECKED:
        new.check_across()
    return new


def _replaced(obj, name: str, value):
    """``dataclasses.replace(obj, **{name: value})`` for the frozen parameter dataclasses (fields
    only, no __post_init__): the instance's fields copied with one changed, without replace's
    keyword __init__ (a sensitivity call builds some forty parameter sets)."""
    new = object.__new__(type(obj))
    new.__dict__.update(obj.__dict__)
    object.__setattr__(new, name, value)
    return new


def perturbed_model(model: Model, name: str, value: float, pending: list | None = None) -> Model:
    """The model of ``model``'s parameters with ``name`` = value [SI], its geometry and structure
    reused where the step changes neither (module docstring); ParameterError out of range.

    ``pending``, a list: a model whose static_psub_coef must be computed (flow inlet) is built with
    (0, 0) in its place and appended, for ``complete_static_psub(pending)`` to compute them all in
    one compiled call before the models are used."""
    params = perturbed_params(model.params, name, value)
    group = GROUP.get(name)
    num = params.numerics
    if name in CHANNEL_UNREAD:
        geo = replace(model.geometry, params=params.geometry)
    elif group == "geometry" or name in GRID:
        geo = _geometry(params.geometry, num.n_body, num.throat_refine)
    else:
        geo = model.geometry
    if name in SPRINGS_ONLY:
        st = Structure.from_mass(model.structure.mass, params.geometry, params.structure)
    elif group in ("geometry", "structure") and name not in STRUCTURE_UNREAD:
        st = _structure(params.geometry, params.structure)
    else:
        st = model.structure
    # the steady flow at rest (static_psub_coef) sees neither the structure nor the contact
    keep = model.static_psub_coef if group in ("structure", "contact") else None
    if keep is None and pending is not None and params.airways.inlet == "flow":
        new = Model.assemble(params, geo, st, (0.0, 0.0))
        pending.append(new)
        return new
    return Model.assemble(params, geo, st, keep)


def complete_static_psub(pending: list, stacked: tuple | None = None, rows=None) -> None:
    """Set the static_psub_coef of the models ``perturbed_model`` left pending: Model.assemble's
    steady pressures at rest (U0 = 1, 2 m/s), for all of them in one compiled call (the same
    numbers, ``physics.model_batch``).  ``stacked``: a ``model_batch.stack`` that holds them (at
    ``rows``) to evaluate them in, its coefficients set too; else they are stacked here."""
    if not pending:
        return
    n = len(pending)
    if stacked is None:
        stacked, rows = stack(pending), np.arange(n)
    p = steady_rates(stacked, np.repeat(rows, 2), np.zeros((2 * n, 4)), np.tile([1.0, 2.0], n))[1]
    for k, m in enumerate(pending):
        object.__setattr__(m, "static_psub_coef", static_psub_coefficients(float(p[2 * k]), float(p[2 * k + 1])))
    restack_static_psub(stacked, rows, pending)
    pending.clear()
