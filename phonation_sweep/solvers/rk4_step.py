"""The explicit step of ``simulate.integrate``: classic RK4 with the work and loss integrated alongside."""
from __future__ import annotations

from ..physics.kernel import kernel
from ..physics.model import evaluate
from .stiff_step import _power


@kernel(by_address=True)
def _rk4(y, t, h, U0a, U0rate, QF, ps2, ps1, phase, m, res, Hbuf, pbuf, k1, k2, k3, k4, tmp, out, dw, p1,
         k1_ready):
    """One RK4 step of size h; ``dw`` receives the step's aerodynamic work and damping loss [J]
    integrated with the same weights.  With ``k1_ready`` the first stage, the rate k1 and its powers
    p1 (aero, damping) at (t, y), is taken as given (the same evaluation, not repeated); otherwise
    it is evaluated into k1 and p1."""
    B = m[7]
    n = y.shape[0]
    if not k1_ready:
        evaluate(y, t, U0a, U0rate, QF, ps2, ps1, phase, m, res, Hbuf, pbuf, k1)
        p1[0], p1[1] = _power(y, k1, res, B)
    pa1, pd1 = p1[0], p1[1]
    for i in range(n):
        tmp[i] = y[i] + 0.5 * h * k1[i]
    evaluate(tmp, t + 0.5 * h, U0a, U0rate, QF, ps2, ps1, phase, m, res, Hbuf, pbuf, k2)
    pa2, pd2 = _power(tmp, k2, res, B)
    for i in range(n):
        tmp[i] = y[i] + 0.5 * h * k2[i]
    evaluate(tmp, t + 0.5 * h, U0a, U0rate, QF, ps2, ps1, phase, m, res, Hbuf, pbuf, k3)
    pa3, pd3 = _power(tmp, k3, res, B)
    for i in range(n):
        tmp[i] = y[i] + h * k3[i]
    evaluate(tmp, t + h, U0a, U0rate, QF, ps2, ps1, phase, m, res, Hbuf, pbuf, k4)
    pa4, pd4 = _power(tmp, k4, res, B)
    for i in range(n):
        out[i] = y[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    dw[0] = h / 6.0 * (pa1 + 2.0 * pa2 + 2.0 * pa3 + pa4)
    dw[1] = h / 6.0 * (pd1 + 2.0 * pd2 + 2.0 * pd3 + pd4)
