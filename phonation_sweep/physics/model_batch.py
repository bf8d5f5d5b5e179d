"""The rates of many models at many states in one compiled call.

A finite difference over every parameter evaluates the right-hand side of some forty nearby models
(``physics/perturbed.py``) at a few states each; one ``Model.steady_rate`` or ``Model.rates`` call
per model and state costs more in Python and numba's dispatch than in the kernel itself.
``steady_rates(stack(models), index, Y, drive)`` takes the models' arrays stacked (grids padded to the
longest; the kernel reads only a grid's own nodes) and evaluates every row (model index, state, drive) with the same
compiled ``model.evaluate`` (the kernel ``model.evaluate_rows``, whose case of one model is
``Model.rates``): the rate is ``Model.steady_rate``'s, and the subglottal pressure, bit for bit
(``tests/test_model_batch.py``).
"""
from __future__ import annotations

import numpy as np

from .model import evaluate_rows


def stack(models) -> tuple:
    """The arrays of ``models`` stacked along a first axis, in the order ``model.evaluate_rows`` takes
    them after ``phase``: per model, then their distinct channel geometries (most steps keep the
    model's own) with each model's geometry row, the grids padded with zeros to the longest."""
    geos = {}
    for m in models:
        geos.setdefault(id(m.geometry), m.geometry)
    row = {key: i for i, key in enumerate(geos)}
    geos = list(geos.values())
    n = max(g.x.shape[0] for g in geos)

    def grid(get, rows):
        out = np.zeros((len(geos), rows, n)) if rows else np.zeros((len(geos), n))
        for k, g in enumerate(geos):
            a = get(g)
            out[k, ..., :a.shape[-1]] = a
        return out
    return (np.array([m.flow_factor for m in models]), np.array([m.static_psub_coef for m in models], dtype=float),
            np.array([m.fl for m in models]), np.array([m.structure.M for m in models]),
            np.array([m.structure.B for m in models]), np.array([m.structure.K for m in models]),
            np.array([m.ct for m in models]), np.array([m.aw for m in models]),
            np.array([row[id(m.geometry)] for m in models], dtype=np.int64),
            grid(lambda g: g.x, 0), np.array([g.x.shape[0] for g in geos], dtype=np.int64),
            grid(lambda g: g.a_rest, 0), grid(lambda g: g.phi, 2), grid(lambda g: g.Phi, 2),
            np.array([g.coef for g in geos]))


def restack_static_psub(stacked: tuple, rows, models) -> None:
    """Write the static_psub_coef of ``models`` into the rows ``rows`` of ``stacked`` (``stack``)."""
    stacked[1][np.asarray(rows, dtype=np.int64)] = [m.static_psub_coef for m in models]


def steady_rates(stacked: tuple, index, Y, drive, phase: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """(rates (k, n_state), P_sub (k,) [Pa]) of the rows i: model index[i] of ``stacked`` (= stack(models))
    at the state Y[i] and the steady drive drive[i] (U0 [m/s], or P_lung [Pa]) in the phase
    ``phase`` (1: open): ``Model.steady_rate`` for phase 1 and ``Model.rates`` (rate only)
    otherwise, in one compiled call for all rows.  The models share one inlet (one state length)."""
    Y = np.ascontiguousarray(Y, dtype=float)
    dy = np.empty_like(Y)
    psub = np.empty(Y.shape[0])
    evaluate_rows(Y, np.ascontiguousarray(drive, dtype=float), np.ascontiguousarray(index, dtype=np.int64),
                  phase, *stacked, dy, psub)
    return dy, psub
