"""Per-sample diagnostics of a run: gap, flows, pressures and loads from one rate evaluation.

``simulate.integrate`` takes them from the first stage of the step that starts at a stored
sample; :func:`diagnostics` evaluates them afresh for given samples (the same numbers).  The
error-controlled integrator interpolates them between exact ones (:func:`_lagrange4`), where
:func:`extrapolation_agrees` finds them smooth enough.
"""
from __future__ import annotations

import numpy as np

from ..physics.kernel import kernel
from ..physics.flow import R_G, R_OPEN, R_PSUB0, R_PSUBA, R_QFS, R_QMIN, R_XFS, R_XMIN
from ..physics.model import D_FH, D_PFS, D_PSUB, D_QDOT, D_SIZE, D_STRESS, aero_generalized_force, evaluate
from .embedded_rk import dense


@kernel
def _diag_row(res, dy, y, t, U0a, U0rate, QF, out):
    """The :func:`diagnostics` columns of one sample into ``out`` from ``evaluate``'s ``res`` and rate
    ``dy`` at (t, y)."""
    if y.shape[0] == 4:
        psub = res[R_PSUB0] + res[R_PSUBA] * dy[2] + res[R_PSUBA + 1] * dy[3]
    else:
        psub = res[D_PSUB]
    out[0] = res[R_G]
    out[1] = res[R_XMIN]
    out[2] = res[R_XFS]
    out[3] = psub
    out[4] = res[R_QMIN] if res[R_OPEN] > 0 else 0.0
    out[5] = res[R_OPEN]
    out[6], out[7] = aero_generalized_force(res, dy)   # added-mass part included
    out[8] = res[D_FH]
    out[9] = res[D_STRESS]
    is_open = res[R_OPEN] > 0
    if y.shape[0] == 4:
        out[10] = (U0a + U0rate * t) * QF if is_open else 0.0
    else:
        out[10] = y[4] if is_open else res[D_QDOT]
    out[11] = res[R_QFS] if is_open else 0.0
    out[12] = res[D_PFS]
    out[13] = res[D_QDOT] if is_open else 0.0


@kernel
def _lagrange4(tk, tn, dn, out):
    """The cubic through (tn[j], dn[j]) for j = 0..3 at time tk, into ``out`` (one row per node)."""
    for r in range(out.shape[0]):
        out[r] = 0.0
    for j in range(4):
        lj = 1.0
        for i in range(4):
            if i != j:
                lj *= (tk - tn[i]) / (tn[j] - tn[i])
        for r in range(out.shape[0]):
            out[r] += lj * dn[j, r]


@kernel
def extrapolation_agrees(t0, t1, t2, d0, d1, d2, te, de, tol):
    """Whether the quadratic through the diagnostics rows (t0, d0), (t1, d1), (t2, d2), extrapolated
    to te, is within ``tol`` x max |d| over the four rows of ``de`` in every column from 2 on (the
    gap and x_min are exact from the state anyway)."""
    l0 = (te - t1) * (te - t2) / ((t0 - t1) * (t0 - t2))
    l1 = (te - t0) * (te - t2) / ((t1 - t0) * (t1 - t2))
    l2 = (te - t0) * (te - t1) / ((t2 - t0) * (t2 - t1))
    for r in range(2, de.shape[0]):
        size = max(max(abs(d0[r]), abs(d1[r])), max(abs(d2[r]), abs(de[r])))
        if not abs(l0 * d0[r] + l1 * d1[r] + l2 * d2[r] - de[r]) <= tol * size:
            return False
    return True


@kernel
def dense_diagnostics(theta, h, t, y, w, K, PW, U0a, U0rate, QF, ps2, ps1, phase, m, res, Hbuf, pbuf, dy, ytry,
                      wtry, out):
    """The diagnostics row ``out`` at t + theta h within the last Dormand-Prince step from (t, y)
    (its dense output ``ytry``, ``wtry``; one rate evaluation)."""
    dense(theta, h, y, w, K, PW, ytry, wtry)
    evaluate(ytry, t + theta * h, U0a, U0rate, QF, ps2, ps1, phase, m, res, Hbuf, pbuf, dy)
    _diag_row(res, dy, ytry, t + theta * h, U0a, U0rate, QF, out)


@kernel
def output_buffers(max_out, ns, max_ev, n_grid):
    """The arrays of one integrator call: samples (ts, ys, ws, phases, dg with NaN diagnostics),
    events (ev_t, ev_kind) and the rate evaluation's work arrays (res, Hbuf, pbuf)."""
    return (np.empty(max_out), np.empty((max_out, ns)), np.empty((max_out, 2)), np.empty(max_out, dtype=np.int8),
            np.full((max_out, 14), np.nan), np.empty(max_ev), np.empty(max_ev, dtype=np.int8), np.zeros(D_SIZE),
            np.empty(n_grid), np.empty((4, n_grid)))


@kernel
def diagnostics(ts, ys, phases, U0a, U0rate, QF, ps2, ps1, m, n_grid):
    """Per-sample derived quantities: (n, 14) columns g, x_min, x_FS, P_sub, Q_min, open,
    F_aero1, F_aero2, contact force, stress, Q_in, Q_FS, p_FS, Q_in'."""
    n = ts.shape[0]
    out = np.empty((n, 14))
    res = np.zeros(D_SIZE)
    Hbuf = np.empty(n_grid)
    pbuf = np.empty((4, n_grid))
    dy = np.empty(ys.shape[1])
    for i in range(n):
        evaluate(ys[i], ts[i], U0a, U0rate, QF, ps2, ps1, phases[i], m, res, Hbuf, pbuf, dy)
        _diag_row(res, dy, ys[i], ts[i], U0a, U0rate, QF, out[i])
    return out
