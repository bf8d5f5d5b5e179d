"""The Dormand-Prince 5(4) embedded Runge-Kutta pair as data, its step and its dense output.

Dormand & Prince (1980), J. Comput. Appl. Math. 6: seven stages, the seventh at the new state
(first same as last, FSAL), a 5th-order solution with a 4th-order embedded one whose difference
is the local error estimate; the dense output is Shampine's 4th-order continuous extension
(Shampine 1986, Math. Comp. 46), the same coefficients as scipy's ``RK45``.  The method is the
tableau below (``C``, ``A``, ``B``, ``E`` = b - b_hat, ``P`` the dense-output polynomials);
``tests/test_embedded_rk.py`` checks its order conditions and convergence on its own.

The aerodynamic work and damping loss are quadrature components of the same step: their rates,
the powers at the stages, are integrated with the weights ``B`` (and ``P`` for dense output).
"""
from __future__ import annotations

import numpy as np

from ..physics.kernel import kernel
from ..physics.model import evaluate
from .stiff_step import _power

#: stage times c_i
C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0, 1.0])
#: stage coefficients a_ij (row 7 = B: the seventh stage is at the new state, FSAL)
A = np.array([
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [1 / 5, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3 / 40, 9 / 40, 0.0, 0.0, 0.0, 0.0],
    [44 / 45, -56 / 15, 32 / 9, 0.0, 0.0, 0.0],
    [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0.0, 0.0],
    [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656, 0.0],
    [35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84],
])
#: weights of the 5th-order solution
B = np.array([35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0.0])
#: b - b_hat: the error estimate is h sum_i E_i k_i (b_hat the 4th-order weights)
E = np.array([-71 / 57600, 0.0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40])
#: dense output: b_i(theta) = sum_k P[i, k] theta^(k + 1), 0 <= theta <= 1 (b_i(1) = B_i)
P = np.array([
    [1.0, -8048581381 / 2820520608, 8663915743 / 2820520608, -12715105075 / 11282082432],
    [0.0, 0.0, 0.0, 0.0],
    [0.0, 131558114200 / 32700410799, -68118460800 / 10900136933, 87487479700 / 32700410799],
    [0.0, -1754552775 / 470086768, 14199869525 / 1410260304, -10690763975 / 1880347072],
    [0.0, 127303824393 / 49829197408, -318862633887 / 49829197408, 701980252875 / 199316789632],
    [0.0, -282668133 / 205662961, 2019193451 / 616988883, -1453857185 / 822651844],
    [0.0, 40617522 / 29380423, -110615467 / 29380423, 69997945 / 29380423],
])
#: order of the embedded (lower-order) solution: the step-size exponent is 1 / (ORDER_LOW + 1)
ORDER_LOW = 4
N_STAGE = 7


@kernel(by_address=True)
def dp_step(y, t, h, U0a, U0rate, QF, ps2, ps1, phase, m, res, Hbuf, pbuf, K, PW, tmp, out, err, dw):
    """One Dormand-Prince step of size h from (t, y) with the first stage K[0] (rate at y) and its
    powers PW[0] given.  Fills the stages K[1..6] and their powers PW (aero, damping) [W];
    ``out`` receives the 5th-order state, ``err`` the error estimate (state units), ``dw`` the
    step's aerodynamic work and damping loss [J].  The last stage is at ``out``: K[6], PW[6] and
    ``res`` are the next step's first stage (FSAL)."""
    n = y.shape[0]
    Bm = m[7]
    for s in range(1, N_STAGE):
        for i in range(n):
            acc = 0.0
            for j in range(s):
                acc += A[s, j] * K[j, i]
            tmp[i] = y[i] + h * acc
        evaluate(tmp, t + C[s] * h, U0a, U0rate, QF, ps2, ps1, phase, m, res, Hbuf, pbuf, K[s])
        PW[s, 0], PW[s, 1] = _power(tmp, K[s], res, Bm)
    for i in range(n):
        out[i] = tmp[i]
        acc = 0.0
        for j in range(N_STAGE):
            acc += E[j] * K[j, i]
        err[i] = h * acc
    for c in range(2):
        acc = 0.0
        for j in range(N_STAGE):
            acc += B[j] * PW[j, c]
        dw[c] = h * acc


@kernel
def dense(theta, h, y, w, K, PW, yout, wout):
    """The state ``yout`` and work/loss ``wout`` at t + theta h (0 <= theta <= 1) within the last
    :func:`dp_step` from (t, y) with work/loss ``w`` at t (4th-order continuous extension)."""
    n = y.shape[0]
    for i in range(n):
        yout[i] = y[i]
    for c in range(2):
        wout[c] = w[c]
    for j in range(N_STAGE):
        # h b_j(theta), one weight at a time (no array allocated per call)
        hb = h * theta * (P[j, 0] + theta * (P[j, 1] + theta * (P[j, 2] + theta * P[j, 3])))
        for i in range(n):
            yout[i] += hb * K[j, i]
        for c in range(2):
            wout[c] += hb * PW[j, c]
