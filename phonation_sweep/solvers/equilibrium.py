"""Static equilibrium of the model at a steady inlet velocity U0: Newton, continued from rest.

Also the compiled pieces of the threshold search's equilibria: Newton with finite differences
(``_equilibrium``, the reference's verdict on a lost equilibrium), with the analytic Jacobian
(``_equilibrium_exact``), Broyden's updates (``_equilibrium_broyden``), and the fold of the static
branch (``_static_fold``: Newton on r = 0, det dr/dV = 0; ``sensitivity_fold.locate_fold`` solves
the same system in Python on the full state for the sensitivities of every inlet).
"""
from __future__ import annotations

import numpy as np
from ..physics.kernel import njit

from ..physics.jacobian import rate_jacobian
from ..physics.kernel import kernel
from ..physics.model import D_SIZE, Model, evaluate


@njit(cache=True, inline="always")
def _rate(y, U0, H0, m, res, Hbuf, pbuf, dy):
    """The open-glottis right-hand side at steady inlet velocity U0."""
    evaluate(y, 0.0, U0, 0.0, H0, 0.0, 0.0, 1, m, res, Hbuf, pbuf, dy)


@kernel(by_address=True)
def _equilibrium(U0, V1, V2, H0, scale1, scale2, m, res, Hbuf, pbuf):
    """Newton on the accelerations at rest velocity; returns (V1, V2, code): code 0 converged,
    1 no convergence (no equilibrium nearby: the static branch has folded), 2 the equilibrium
    closes the glottis (g reaches the closure gap).  No early give-up: next to a closure the damped
    steps stay large for more than 10 iterations before g reaches the closure gap, and giving up
    there reported a fold at the wrong U0 (``tests/test_sensitivity_local.py``, the closure case)."""
    y = np.zeros(4)
    dy = np.empty(4)
    dy2 = np.empty(4)
    gc = m[0][5]
    for it in range(40):
        y[0] = V1
        y[1] = V2
        y[2] = 0.0
        y[3] = 0.0
        _rate(y, U0, H0, m, res, Hbuf, pbuf, dy)
        if res[13] < 0.5 or res[6] <= gc:   # closed: no open-glottis equilibrium here
            return V1, V2, 2
        r1 = dy[2]
        r2 = dy[3]
        J = np.empty((2, 2))
        for j in range(2):
            hstep = 1e-6 * (scale1 if j == 0 else scale2)
            y[j] += hstep
            _rate(y, U0, H0, m, res, Hbuf, pbuf, dy2)
            y[j] -= hstep
            J[0, j] = (dy2[2] - r1) / hstep
            J[1, j] = (dy2[3] - r2) / hstep
        V1, V2, code = _newton_step(V1, V2, J[0, 0], J[0, 1], J[1, 0], J[1, 1], r1, r2, res[6], scale1, scale2,
                                    1e-12)
        if code >= 0:
            return V1, V2, code
    return V1, V2, 1


@njit(cache=True, inline="always")
def _newton_step(V1, V2, j11, j12, j21, j22, r1, r2, g, scale1, scale2, conv):
    """One damped Newton step on the accelerations (r1, r2) with the 2x2 Jacobian (j..): returns
    (V1, V2, code) with code 0 converged (a step below ``conv``, 1e-12 but next to a fold, of the
    scales), 1 a singular matrix
    (V unchanged), -1 go on.  A step that would move either end of the body by more than 0.3 of
    the gap g is shortened to that."""
    det = j11 * j22 - j12 * j21
    if det == 0.0 or not np.isfinite(det):
        return V1, V2, 1
    d1 = -(j22 * r1 - j12 * r2) / det
    d2 = -(j11 * r2 - j21 * r1) / det
    # damp steps that would close the channel
    lim = 0.3 * g
    mag = abs(d2) + abs(d1) * scale2 / scale1
    if mag > lim:
        d1 *= lim / mag
        d2 *= lim / mag
    V1 += d1
    V2 += d2
    if abs(d1) < conv * scale1 and abs(d2) < conv * scale2:
        return V1, V2, 0
    return V1, V2, -1


@njit(cache=True, inline="always")
def _equilibrium_exact(U0, V1, V2, H0, scale1, scale2, m, res, Hbuf, pbuf, J, conv):
    """``_equilibrium`` with the analytic Jacobian (``physics/jacobian.rate_jacobian``; only where
    ``derived_for``): the same damping, iterations, codes and convergence test (with ``conv`` 1e-12;
    next to a fold, where rounding keeps Newton's steps above that, 1e-9: ``_newton_step``), one
    right-hand side and one Jacobian pass per step instead of three right-hand sides.  With code 0
    ``J`` holds the state matrix at the last iterate (within ``conv`` of the scales of the returned
    point).

    Tried and not kept: damping by the gap that a step closes (g is concave in V, so
    g(V + s d) >= 0.7 g for s = 0.3 g / (g - g(V + d))) instead of the bound on the body's
    movement (0.3 g at either end, which a large rotation about L1 hits although it moves the gap
    little: tens of iterations after a long stride).  Next to a fold it let Newton jump from a
    long stride's predictor to the unstable branch, and on the 50 x 50 grid 10 divergence points
    became flutter at the lattice point below the fold."""
    y = np.zeros(4)
    dy = np.empty(4)
    fl, x, a_rest, phi, Phi, c, M, B, K, ct, aw = m
    gc = fl[5]
    for it in range(40):
        y[0] = V1
        y[1] = V2
        _rate(y, U0, H0, m, res, Hbuf, pbuf, dy)
        if res[13] < 0.5 or res[6] <= gc:   # closed: no open-glottis equilibrium here
            return V1, V2, 2
        rate_jacobian(y, 0.0, fl, x, phi, Phi, c, M, B, K, ct, aw, res, Hbuf, dy, U0 * H0, 0.0, J)
        V1, V2, code = _newton_step(V1, V2, J[2, 0], J[2, 1], J[3, 0], J[3, 1], dy[2], dy[3], res[6], scale1,
                                    scale2, conv)
        if code >= 0:
            return V1, V2, code
    return V1, V2, 1


@njit(cache=True, inline="always")
def _equilibrium_broyden(U0, V1, V2, H0, scale1, scale2, m, res, Hbuf, pbuf, J2, J, exact):
    """``_equilibrium`` from (V1, V2) with the 2x2 Jacobian of the accelerations ``J2`` known
    approximately (at a nearby U0), updated by Broyden's rank-one formula: one right-hand side per
    step instead of three.  The same convergence test (a step below 1e-12 of the scales); anything
    unusual (slow convergence, a closed iterate, a singular matrix, a step that ``_equilibrium``
    would damp) returns code 1 and (V1, V2): the caller hands over to Newton from there.  Returns (V1, V2, code,
    filled): with ``exact`` and code 0, ``filled`` says that ``J`` holds the analytic state matrix
    at the last iterate (within 1e-12 of the scales; ``exact`` only where ``derived_for``)."""
    y = np.zeros(4)
    dy = np.empty(4)
    fl, x, a_rest, phi, Phi, c, M, B, K, ct, aw = m
    gc = fl[5]
    # scaled coordinates z = V / scale keep the matrix well conditioned
    j11, j12, j21, j22 = J2[0, 0] * scale1, J2[0, 1] * scale2, J2[1, 0] * scale1, J2[1, 1] * scale2
    W1, W2 = V1, V2
    r1p = r2p = z1 = z2 = 0.0
    for it in range(12):
        y[0] = W1
        y[1] = W2
        _rate(y, U0, H0, m, res, Hbuf, pbuf, dy)
        if res[13] < 0.5 or res[6] <= gc:
            break
        r1, r2 = dy[2], dy[3]
        if it > 0:      # Broyden: J += (dr - J dz) dz^T / |dz|^2
            e1 = r1 - r1p - (j11 * z1 + j12 * z2)
            e2 = r2 - r2p - (j21 * z1 + j22 * z2)
            nz = z1 * z1 + z2 * z2
            j11 += e1 * z1 / nz
            j12 += e1 * z2 / nz
            j21 += e2 * z1 / nz
            j22 += e2 * z2 / nz
        det = j11 * j22 - j12 * j21
        if det == 0.0 or not np.isfinite(det):
            break
        z1 = -(j22 * r1 - j12 * r2) / det
        z2 = -(j11 * r2 - j21 * r1) / det
        d1, d2 = z1 * scale1, z2 * scale2
        lim = 0.3 * res[6]
        mag = abs(d2) + abs(d1) * scale2 / scale1
        if mag > lim:
            break
        W1 += d1
        W2 += d2
        r1p, r2p = r1, r2
        if abs(d1) < 1e-12 * scale1 and abs(d2) < 1e-12 * scale2:
            if exact:       # the state matrix at the last iterate, from the rate just evaluated
                rate_jacobian(y, 0.0, fl, x, phi, Phi, c, M, B, K, ct, aw, res, Hbuf, dy, U0 * H0, 0.0, J)
            return W1, W2, 0, exact
    return V1, V2, 1, False


def _scales(model: Model) -> np.ndarray:
    """Typical sizes of the state components for finite differences: a gap of lift, the
    rotation that moves the body's ends by a gap, and their rates at the first frequency."""
    g = model.params.geometry.gap
    w = 2 * np.pi * model.params.structure.f1
    s1 = g / model.params.geometry.L
    return np.array([s1, g, w * s1, w * g])


def static_equilibrium(model: Model, U0: float, V_guess=None, max_step: float = 0.1):
    """The static equilibrium V_s = [V1, V2] at U0 [m/s]; None if there is none (open).

    From ``V_guess`` if given and Newton converges there; otherwise continued from rest in steps
    of at most ``max_step`` [m/s], halved where Newton fails (near a fold of the branch).
    """
    sc = _scales(model)
    res = np.zeros(D_SIZE)
    n = model.geometry.x.shape[0]
    Hbuf, pbuf = np.empty(n), np.empty((4, n))
    m = model.kernel_args()
    H0 = model.flow_factor      # U0 -> inlet flow rate
    if V_guess is not None:
        V1, V2, code = _equilibrium(U0, float(V_guess[0]), float(V_guess[1]), H0, sc[0], sc[1], m, res,
                                    Hbuf, pbuf)
        if code == 0:
            return np.array([V1, V2])
    U, V1, V2, dU = 0.0, 0.0, 0.0, max_step
    while U < U0:
        Un = min(U + dU, U0)
        W1, W2, code = _equilibrium(Un, V1, V2, H0, sc[0], sc[1], m, res, Hbuf, pbuf)
        if code != 0:
            dU /= 2
            if dU < 1e-6 * max(U0, 1.0):
                return None
            continue
        U, V1, V2 = Un, W1, W2
        dU = min(1.5 * dU, max_step)
    return np.array([V1, V2])


@kernel(inline="always")
def _rate_det(U0, V1, V2, H0, scale1, scale2, m, res, Hbuf, pbuf, y, dy, J):
    """The accelerations (dy[2], dy[3]) at rest velocity and the determinant of the static block
    d(V'')/dV in the scaled coordinates V / scale (analytic, ``rate_jacobian``; only where
    ``derived_for``); returns (r1, r2, det, open) with ``open`` False where the glottis is closed."""
    fl, x, a_rest, phi, Phi, c, M, B, K, ct, aw = m
    y[0] = V1
    y[1] = V2
    y[2] = 0.0
    y[3] = 0.0
    _rate(y, U0, H0, m, res, Hbuf, pbuf, dy)
    if res[13] < 0.5 or res[6] <= fl[5]:
        return dy[2], dy[3], 0.0, False
    rate_jacobian(y, 0.0, fl, x, phi, Phi, c, M, B, K, ct, aw, res, Hbuf, dy, U0 * H0, 0.0, J)
    return dy[2], dy[3], (J[2, 0] * J[3, 1] - J[2, 1] * J[3, 0]) * scale1 * scale2, True


@kernel(lazy="Tuple((float64, float64, float64, int64))")
def _static_fold(U_lo, V1, V2, H0, scale1, scale2, m, res, Hbuf, pbuf):
    """The fold (turning point in U0) of the static branch through the equilibrium (V1, V2) at
    ``U_lo``: Newton on the extended system r(V, U0) = 0, det(dr/dV) = 0 (r the accelerations at
    rest velocity; the minimally extended system of a fold, regular where the fold is quadratic),
    started from (V1, V2, U_lo).  r and dr/dV are analytic (``rate_jacobian``; only where
    ``derived_for``), the derivatives of the determinant and dr/dU0 forward differences (they only
    steer Newton: the fold found solves r = 0 and det = 0 to rounding).  Steps are damped as
    ``_equilibrium`` damps them (either end of the body by at most 0.3 of the gap).  Returns
    (U_f [m/s], V1, V2, code): code 0 converged (a step below 1e-11 of the scales and of U0),
    1 not (no convergence in 30 steps, a singular system, U0 leaving [U_lo / 2, 2 U_lo + 1]),
    2 an iterate closes the glottis."""
    y = np.zeros(4)
    dy = np.empty(4)
    J = np.empty((4, 4))
    U = U_lo
    for it in range(30):
        r1, r2, D, op = _rate_det(U, V1, V2, H0, scale1, scale2, m, res, Hbuf, pbuf, y, dy, J)
        if not op:
            return U, V1, V2, 2
        g = res[6]
        a11, a12, a21, a22 = J[2, 0] * scale1, J[2, 1] * scale2, J[3, 0] * scale1, J[3, 1] * scale2
        h = 1e-7
        _, _, D1, op1 = _rate_det(U, V1 + h * scale1, V2, H0, scale1, scale2, m, res, Hbuf, pbuf, y, dy, J)
        _, _, D2, op2 = _rate_det(U, V1, V2 + h * scale2, H0, scale1, scale2, m, res, Hbuf, pbuf, y, dy, J)
        hU = 1e-7 * max(U, 1.0)
        r1u, r2u, Du, opu = _rate_det(U + hU, V1, V2, H0, scale1, scale2, m, res, Hbuf, pbuf, y, dy, J)
        if not (op1 and op2 and opu):
            return U, V1, V2, 2
        # the 3 x 3 Newton system in (z1, z2, U0), z = V / scale, by Cramer's rule
        b1, b2, b3 = (r1u - r1) / hU, (r2u - r2) / hU, (Du - D) / hU
        c1, c2 = (D1 - D) / h, (D2 - D) / h
        det = a11 * (a22 * b3 - b2 * c2) - a12 * (a21 * b3 - b2 * c1) + b1 * (a21 * c2 - a22 * c1)
        if det == 0.0 or not np.isfinite(det):
            return U, V1, V2, 1
        f1, f2, f3 = -r1, -r2, -D
        dz1 = (f1 * (a22 * b3 - b2 * c2) - a12 * (f2 * b3 - b2 * f3) + b1 * (f2 * c2 - a22 * f3)) / det
        dz2 = (a11 * (f2 * b3 - b2 * f3) - f1 * (a21 * b3 - b2 * c1) + b1 * (a21 * f3 - f2 * c1)) / det
        dU = (a11 * (a22 * f3 - f2 * c2) - a12 * (a21 * f3 - f2 * c1) + f1 * (a21 * c2 - a22 * c1)) / det
        d1, d2 = dz1 * scale1, dz2 * scale2
        lim = 0.3 * g
        mag = abs(d2) + abs(d1) * scale2 / scale1
        if mag > lim:
            d1 *= lim / mag
            d2 *= lim / mag
            dU *= lim / mag
        V1 += d1
        V2 += d2
        U += dU
        if not (0.5 * U_lo <= U <= 2.0 * U_lo + 1.0):
            return U, V1, V2, 1
        if abs(d1) < 1e-11 * scale1 and abs(d2) < 1e-11 * scale2 and abs(dU) < 1e-11 * max(U, 1.0):
            return U, V1, V2, 0
    return U, V1, V2, 1
