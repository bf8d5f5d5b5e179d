"""A linearly implicit step for the airway inlets near closure: the Rosenbrock-W method ROS34PW2.

The relaxation time tau of the inlet flow Q_in (inertance over resistance) falls like g^2 as the
glottis closes, down to about 0.01 us at g = 1 um, so an explicit step is limited to about tau.
Where tau is below the step, ``simulate.integrate`` takes this step instead: ROS34PW2 (Rang &
Angermann 2005, BIT Numer. Math. 45): four stages, order 3, L-stable and stiffly accurate, and a
W-method, i.e. of order 3 with any approximation J of the Jacobian.  The stiffness enters only
through the linear solves with W = I - gamma h J, so the step is not limited by tau.

J is the Jacobian of the whole state rate (V, V', Q_in, P_sub) by forward differences at the
start of the step (one evaluation per state component): the stiff mode is the relaxation of the
flow through the throat, Q_in + Phi(x) . V', which couples Q_in with V'' through the air column's
inertia (the Schur complement S), so a scalar 1/tau alone does not describe it.  J then lags
the state within the step, so the caller bounds the step by a fraction of g / |dg/dt|: the
stiffness, about 1/g^2, then changes by a bounded factor within a step.

The aerodynamic work and damping loss are quadrature components of the same method (their rows
of J are zero, which a W-method allows), so the energy balance is kept to the method's order.
Time enters only through the drive U0(t), evaluated at the stage times; as a W-method the step
needs no time derivative of the rate.
"""
from __future__ import annotations

import numpy as np

from ..physics.kernel import kernel
from ..physics.model import aero_generalized_force, evaluate

# ROS34PW2 (Rang & Angermann 2005): alpha_ij, gamma_ij (i > j), gamma, weights b
GAMMA = 0.43586652150845900
A21 = 0.87173304301691801
A31, A32 = 0.84457060015369423, -0.11299064236484185
A41, A42, A43 = 0.0, 0.0, 1.0
G21 = -0.87173304301691801
G31, G32 = -0.90338057013044082, 0.054180672388095326
G41, G42, G43 = 0.24212380706095346, -1.2232505839045147, 0.54526025533510214
B1, B2, B3, B4 = G41, G42, 1.0 + G43, GAMMA
#: the embedded second-order weights b_hat (Rang & Angermann 2005): h-independent error estimate
#: sum_i (b_i - b_hat_i) K_i of ``w_error``, of order 2 + 1 in h
BH1, BH2, BH3, BH4 = 0.37810903145819369, -0.096042292212423178, 0.5, 0.2179332607542295
ORDER_EMBEDDED = 2
#: stage times alpha_i = sum_j alpha_ij
C2, C3, C4 = A21, A31 + A32, A41 + A42 + A43

#: smallest finite-difference increment per state component (V1 rad, V2 m, V1' rad/s, V2' m/s,
#: Q_in m^2/s, P_sub Pa), relative increments are 1e-7 of |y| above it
FD_FLOOR = np.array([1e-11, 1e-11, 1e-8, 1e-8, 1e-10, 1e-4])


@kernel
def _power(y, dy, res, B):
    """(aerodynamic power, damping power) [W] at a state whose derivative was just evaluated."""
    Fa1, Fa2 = aero_generalized_force(res, dy)
    pa = Fa1 * y[2] + Fa2 * y[3]
    pd = (y[2] * (B[0, 0] * y[2] + B[0, 1] * y[3]) + y[3] * (B[1, 0] * y[2] + B[1, 1] * y[3]))
    return pa, pd


@kernel
def copy_into(dst, src):
    """dst[i] = src[i] for every i of ``src`` (a loop: a slice assignment would make numba compile
    its shape-mismatch message, seconds of compile time for one line)."""
    for i in range(src.shape[0]):
        dst[i] = src[i]


@kernel
def work_arrays(ns):
    """The stiff step's work arrays (J, W, piv, K) for a state of ns components."""
    return np.zeros((ns, ns)), np.zeros((ns, ns)), np.zeros(ns, dtype=np.int64), np.zeros((4, ns))


@kernel(lazy=True)
def prepare(y, t, U0a, U0rate, QF, ps2, ps1, phase, m, res, Hbuf, pbuf, f0, J, ytmp, ftmp, p0, f0_ready, j0, j1):
    """The rate f0 = f(y), the powers p0 (aero, damping) at y and the forward-difference Jacobian J
    in its columns j0 <= j < j1, the other columns zero (with ``f0_ready`` f0 and p0 are given: the
    caller's evaluation at y, not repeated).  A W-method keeps its order with any J, so the columns
    of the non-stiff components may be left out (``adaptive`` differences only Q_in and takes the
    columns of V' from it)."""
    n = y.shape[0]
    if not f0_ready:
        evaluate(y, t, U0a, U0rate, QF, ps2, ps1, phase, m, res, Hbuf, pbuf, f0)
        p0[0], p0[1] = _power(y, f0, res, m[7])
    for j in range(n):
        if j < j0 or j >= j1:
            for i in range(n):
                J[i, j] = 0.0
            continue
        for i in range(n):
            ytmp[i] = y[i]
        d = 1e-7 * abs(y[j]) + FD_FLOOR[j]
        ytmp[j] = y[j] + d
        evaluate(ytmp, t, U0a, U0rate, QF, ps2, ps1, phase, m, res, Hbuf, pbuf, ftmp)
        for i in range(n):
            J[i, j] = (ftmp[i] - f0[i]) / d


@kernel(error_model="numpy")
def _factor(J, h, W, piv):
    """LU factors (partial pivoting, in place in W) of I - gamma h J (a zero pivot gives non-finite
    numbers, which the integrator flags as a blow-up, not an exception)."""
    n = J.shape[0]
    for i in range(n):
        for j in range(n):
            W[i, j] = (1.0 if i == j else 0.0) - GAMMA * h * J[i, j]
    for k in range(n):
        p = k
        for i in range(k + 1, n):
            if abs(W[i, k]) > abs(W[p, k]):
                p = i
        piv[k] = p
        if p != k:
            for j in range(n):
                W[k, j], W[p, j] = W[p, j], W[k, j]
        for i in range(k + 1, n):
            W[i, k] /= W[k, k]
            for j in range(k + 1, n):
                W[i, j] -= W[i, k] * W[k, j]


@kernel(error_model="numpy")
def _solve(W, piv, b):
    """Solve in place with the factors of ``_factor``."""
    n = b.shape[0]
    for k in range(n):
        p = piv[k]
        if p != k:
            b[k], b[p] = b[p], b[k]
    for k in range(n):
        for i in range(k + 1, n):
            b[i] -= W[i, k] * b[k]
    for i in range(n - 1, -1, -1):
        s = b[i]
        for j in range(i + 1, n):
            s -= W[i, j] * b[j]
        b[i] = s / W[i, i]


@kernel
def _stage(y, t, h, J, W, piv, K, i, a1, a2, a3, g1, g2, g3, ci, args, res, Hbuf, pbuf, tmp, fi):
    """Stage i (1-based, > 1): K[i-1] = W^-1 (h f(y + sum a_j K_j) + h J sum g_j K_j); its powers."""
    U0a, U0rate, QF, ps2, ps1, phase, m = args
    n = y.shape[0]
    for r in range(n):
        tmp[r] = y[r] + a1 * K[0, r] + a2 * K[1, r] + a3 * K[2, r]
    evaluate(tmp, t + ci * h, U0a, U0rate, QF, ps2, ps1, phase, m, res, Hbuf, pbuf, fi)
    pa, pd = _power(tmp, fi, res, m[7])
    for r in range(n):
        s = 0.0
        for c in range(n):
            s += J[r, c] * (g1 * K[0, c] + g2 * K[1, c] + g3 * K[2, c])
        K[i - 1, r] = h * (fi[r] + s)
    _solve(W, piv, K[i - 1])
    return pa, pd


@kernel(lazy=True)
def w_step(y, t, h, U0a, U0rate, QF, ps2, ps1, phase, m, res, Hbuf, pbuf, f0, J, p0, W, piv, K, tmp, fi,
           out, dw):
    """One ROS34PW2 step of size h from (t, y) with the rate f0, powers p0 and Jacobian J at y
    (``prepare``); ``out`` receives the new state, ``dw`` the step's aerodynamic work and damping
    loss [J].  ``res`` is left at the last stage (time t + h)."""
    n = y.shape[0]
    args = (U0a, U0rate, QF, ps2, ps1, phase, m)
    _factor(J, h, W, piv)
    for r in range(n):
        K[0, r] = h * f0[r]
        K[1, r] = 0.0
        K[2, r] = 0.0
    _solve(W, piv, K[0])
    pa2, pd2 = _stage(y, t, h, J, W, piv, K, 2, A21, 0.0, 0.0, G21, 0.0, 0.0, C2, args, res, Hbuf, pbuf, tmp, fi)
    pa3, pd3 = _stage(y, t, h, J, W, piv, K, 3, A31, A32, 0.0, G31, G32, 0.0, C3, args, res, Hbuf, pbuf, tmp, fi)
    pa4, pd4 = _stage(y, t, h, J, W, piv, K, 4, A41, A42, A43, G41, G42, G43, C4, args, res, Hbuf, pbuf, tmp,
                      fi)
    for r in range(n):
        out[r] = y[r] + B1 * K[0, r] + B2 * K[1, r] + B3 * K[2, r] + B4 * K[3, r]
    dw[0] = h * (B1 * p0[0] + B2 * pa2 + B3 * pa3 + B4 * pa4)
    dw[1] = h * (B1 * p0[1] + B2 * pd2 + B3 * pd3 + B4 * pd4)


@kernel
def w_error(K, err):
    """The local error estimate [state units] of the last :func:`w_step`, from its stages ``K``:
    the difference of the third-order solution and the embedded second-order one."""
    for r in range(K.shape[1]):
        err[r] = (B1 - BH1) * K[0, r] + (B2 - BH2) * K[1, r] + (B3 - BH3) * K[2, r] + (B4 - BH4) * K[3, r]
