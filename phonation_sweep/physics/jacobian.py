"""The analytic Jacobian d(dy/dt)/dy of the flow inlet's right-hand side (``model.derivative``).

For the flow inlet the state is y = [V1, V2, V1', V2'] and

    dy/dt = [V', (M - Fa(V))^-1 r],   r = F0(V, V') - Q_H(V) - B V' - K V,

with F0 and Fa the generalized aerodynamic forces of ``flow.aero_forces`` (``Q_H`` the Hertz
contact force of ``contact.py`` as generalized force).  With a = (M - Fa)^-1 r (the accelerations)

    d a / d y_j = (M - Fa)^-1 (dr/dy_j + (dFa/dy_j) a).

``rate_jacobian`` differentiates the discrete flow of ``aero_forces`` exactly (forward mode, one
pass over the nodes after the rate): the trapezoid sums of the momentum integral and of the
generalized forces, the Bernoulli term and the partial cell at the separation point.  The
separation point moves with V alone, by H(x_FS, V) = eta g(V) (eq. 8):

    dx_FS/dV_j = -(phi_j(x_FS) + eta dg/dV_j) / (dS/dx)(x_FS),   dg/dV = -[x_min - L1, 1]

(S = a + w the surface; g = H0 - max S over the body, so dg/dV follows by the envelope theorem);
phi and Phi at x_FS are interpolated linearly on the cell as in ``aero_forces``, so their
derivatives carry dt/dx_FS.  The throat x_min moves with V1 only where it is a parabola's vertex,
dx_min/dV1 = -1/(2 A).  The contact force depends on V through the penetration delta = -g
(dF/d delta of each law of ``contact.py``) and its arm x_min - L1.  While closed, the flow inlet's
only aerodynamic load is the optional static pressure on the body upstream of x_min, which moves
with x_min.

Derived for the flow inlet with the ``poiseuille`` or ``none`` viscous term and no supraglottal
load (the seed's model and every preset's default); elsewhere ``rate_jacobian`` returns False and
the caller differences the right-hand side.  ``tests/test_jacobian.py`` checks it against
central differences of ``derivative`` over open, near-closure, closed and in-contact states.
"""
from __future__ import annotations

import math

import numpy as np

from .flow import (FL_ETA, FL_H, FL_KPOIS, FL_LSUPRA, FL_NU, FL_RHO, FL_RSUPRA, FL_SLIP, FL_STATIC,
                   FL_VISC, R_FA, R_G, R_OPEN, R_XFS, R_XMIN)
from .geometry import GC_A1, GC_A2, GC_B1, GC_B2, GC_H0, GC_L, GC_L1, GC_XJ, basis, surface
from .kernel import kernel
from .model import CT_DEPTH, CT_ESTAR, CT_KH, CT_LAW, D_FH, D_SIZE, evaluate, static_psub


@kernel
def throat_shift(V1, x_min, c):
    """dx_min/dV1 [m/rad]: -1/(2 A) where the throat is the vertex of a parabola of the body
    (strictly inside its piece, as ``geometry.throat`` finds it), 0 where it sits at a piece's end."""
    for k in range(2):
        if k == 0:
            lo, hi, A, B = 0.0, c[GC_XJ], c[GC_A1], c[GC_B1]
        else:
            lo, hi, A, B = c[GC_XJ], c[GC_L], c[GC_A2], c[GC_B2]
        if A >= 0.0:
            continue
        xs = -(B + V1) / (2 * A)
        if lo < xs < hi and xs == x_min:
            return -1.0 / (2 * A)
    return 0.0


@kernel
def contact_slope(delta, law, kH, E_star, depth):
    """dF/d delta [N/m] of the contact force of ``contact.force_and_stress`` (0 if delta <= 0)."""
    if delta <= 0.0:
        return 0.0
    if law == 1:
        return 0.25 * math.pi * E_star * depth
    if law == 2:
        return kH
    return 1.5 * kH * math.sqrt(delta)


@kernel
def separation_shift(V1, V2, g, x_min, x_fs, eta, x_out, dxm1, c):
    """(dx_FS/dV1, dx_FS/dV2) of ``geometry.separation``'s point: implicit differentiation of
    H(x_FS) = eta g; 0 where it returned the outlet (H never reaches eta g), dx_min/dV where it
    is the throat itself."""
    if x_fs >= x_out:
        return 0.0, 0.0
    if x_fs == x_min:
        return dxm1, 0.0
    ds = surface(x_fs, V1, V2, c)[1]
    if not ds < 0.0:
        return 0.0, 0.0
    b1, b2 = basis(x_fs, c)
    return -(b1 - eta * (x_min - c[GC_L1])) / ds, -(b2 - eta) / ds


@kernel
def open_flow_jacobian(V1, V2, Vd1, Vd2, Qin, Qin_dot, fl, x, phi, Phi, c, g, xm, xfs, dxm1, Hbuf, dF, dFa):
    """dF0/dy (``dF`` (2, 4)) and dFa/dV (``dFa`` (4, 2), rows Fa's (j, k) row-major) of the open
    glottis, for the H on the grid in ``Hbuf`` and the separation point ``xfs`` that
    ``aero_forces`` (qparts False) left: its loop differentiated node by node (module docstring)."""
    n = x.shape[0]
    rho = fl[FL_RHO]
    nu = fl[FL_NU]
    visc = int(fl[FL_VISC])
    kp = fl[FL_KPOIS] if (visc == 1 or visc == 3) else 0.0
    sl = fl[FL_SLIP]
    h = fl[FL_H]
    L1 = c[GC_L1]
    L = c[GC_L]
    H0 = c[GC_H0]
    dxf1, dxf2 = separation_shift(V1, V2, g, xm, xfs, fl[FL_ETA], x[n - 1], dxm1, c)
    kf = n - 1
    while kf > 0 and x[kf] > xfs:
        kf -= 1
    # the separation point's values and their derivatives (V columns; t moves with x_FS)
    if kf < n - 1:
        cell = x[kf + 1] - x[kf]
        t = (xfs - x[kf]) / cell
        Hf = H0 - surface(xfs, V1, V2, c)[0]
        ds = surface(xfs, V1, V2, c)[1]
        b1, b2 = basis(xfs, c)
        dHf1 = -ds * dxf1 - b1
        dHf2 = -ds * dxf2 - b2
        ph1 = (1 - t) * phi[0, kf] + t * phi[0, kf + 1]
        ph2 = (1 - t) * phi[1, kf] + t * phi[1, kf + 1]
        Ph1 = (1 - t) * Phi[0, kf] + t * Phi[0, kf + 1]
        Ph2 = (1 - t) * Phi[1, kf] + t * Phi[1, kf + 1]
        sp1 = (phi[0, kf + 1] - phi[0, kf]) / cell       # d(ph)/dx_FS
        sp2 = (phi[1, kf + 1] - phi[1, kf]) / cell
        sP1 = (Phi[0, kf + 1] - Phi[0, kf]) / cell
        sP2 = (Phi[1, kf + 1] - Phi[1, kf]) / cell
    else:
        Hf = Hbuf[n - 1]
        dHf1, dHf2 = -phi[0, n - 1], -phi[1, n - 1]
        ph1, ph2 = phi[0, n - 1], phi[1, n - 1]
        Ph1, Ph2 = Phi[0, n - 1], Phi[1, n - 1]
        sp1 = sp2 = sP1 = sP2 = 0.0
    dH = np.zeros(4)
    dQ = np.zeros(4)
    dw = np.zeros(4)
    dH[0], dH[1] = dHf1, dHf2
    dQ[0], dQ[1], dQ[2], dQ[3] = (sP1 * Vd1 + sP2 * Vd2) * dxf1, (sP1 * Vd1 + sP2 * Vd2) * dxf2, Ph1, Ph2
    dw[0], dw[1], dw[2], dw[3] = (sp1 * Vd1 + sp2 * Vd2) * dxf1, (sp1 * Vd1 + sp2 * Vd2) * dxf2, ph1, ph2
    Qf = Qin + Ph1 * Vd1 + Ph2 * Vd2
    wf = ph1 * Vd1 + ph2 * Vd2
    uf = Qf / Hf
    vf = kp * nu / (Hf * (Hf + sl))
    duf = np.empty(4)
    f0p = np.empty(4)           # d f0 at the previous node (here the separation point)
    for j in range(4):
        duf[j] = (dQ[j] - uf * dH[j]) / Hf
        dvf = -vf * dH[j] * (1.0 / Hf + 1.0 / (Hf + sl))
        f0p[j] = ((duf[j] * wf + uf * dw[j]) - (Qin_dot + uf * wf) * dH[j] / Hf) / Hf + duf[j] * vf + uf * dvf
    f0v_prev = (Qin_dot + uf * wf) / Hf + uf * vf
    fa1p1 = (sP1 * dxf1 - Ph1 * dHf1 / Hf) / Hf       # d(Ph_k / Hf)/dV_j
    fa1p2 = (sP1 * dxf2 - Ph1 * dHf2 / Hf) / Hf
    fa2p1 = (sP2 * dxf1 - Ph2 * dHf1 / Hf) / Hf
    fa2p2 = (sP2 * dxf2 - Ph2 * dHf2 / Hf) / Hf
    fa1v_prev = Ph1 / Hf
    fa2v_prev = Ph2 / Hf
    f0p1, f0p2, f0p3, f0p4 = f0p[0], f0p[1], f0p[2], f0p[3]
    # scalars, not arrays, in the loop: the accumulators stay in registers
    dI01 = dI02 = dI03 = dI04 = 0.0
    I0 = Ia1 = Ia2 = 0.0
    dIa11 = dIa12 = dIa21 = dIa22 = 0.0       # d Ia_k / dV_j
    # the generalized forces' sums: F0_i by y_j (dF1j: rotation, dF2j: lift); Fa_(ik) by V_j
    dF11 = dF12 = dF13 = dF14 = dF21 = dF22 = dF23 = dF24 = 0.0
    dA111 = dA112 = dA121 = dA122 = dA211 = dA212 = dA221 = dA222 = 0.0
    # the previous body node's values and derivatives (0 at the separation point)
    q1 = q2 = q3 = q4 = 0.0      # d p0
    q0p = 0.0
    qa1p = qa2p = 0.0
    qa11p = qa12p = qa21p = qa22p = 0.0        # d pa_k / dV_j
    bxp = 0.0
    x_prev = xfs
    xb_prev = min(xfs, L)
    dxb1, dxb2 = (dxf1, dxf2) if xfs < L else (0.0, 0.0)
    first = True
    isl_same = sl == 0.0
    for k in range(kf, -1, -1):
        Hk = Hbuf[k]
        iH = 1.0 / Hk
        isl = iH if isl_same else 1.0 / (Hk + sl)
        p1k = phi[0, k]
        p2k = phi[1, k]
        P1k = Phi[0, k]
        P2k = Phi[1, k]
        Qk = Qin + P1k * Vd1 + P2k * Vd2
        wk = p1k * Vd1 + p2k * Vd2
        uk = Qk * iH
        vk = kp * nu * iH * isl
        f0v = (Qin_dot + uk * wk) * iH + uk * vk
        # V_j: dH = -phi_j, so du = u phi_j / H, d(1/H) = phi_j / H^2, dv = v phi_j (1/H + 1/(H + sl))
        cV = uk * iH * (wk * iH + vk) + (Qin_dot + uk * wk) * iH * iH + uk * vk * (iH + isl)
        df1 = cV * p1k
        df2 = cV * p2k
        # V'_j: dQ = Phi_j, dw = phi_j
        cu = iH * (wk * iH + vk)
        cw = uk * iH
        df3 = cu * P1k + cw * p1k
        df4 = cu * P2k + cw * p2k
        hx = 0.5 * (x_prev - x[k])
        dI01 += hx * (df1 + f0p1)
        dI02 += hx * (df2 + f0p2)
        dI03 += hx * (df3 + f0p3)
        dI04 += hx * (df4 + f0p4)
        fa1v = P1k * iH
        fa2v = P2k * iH
        g11 = fa1v * p1k * iH       # d(Phi_1/H)/dV_1
        g12 = fa1v * p2k * iH
        g21 = fa2v * p1k * iH
        g22 = fa2v * p2k * iH
        dIa11 += hx * (g11 + fa1p1)
        dIa12 += hx * (g12 + fa1p2)
        dIa21 += hx * (g21 + fa2p1)
        dIa22 += hx * (g22 + fa2p2)
        if first:       # the partial cell [x_kf, x_FS]: its width moves with x_FS
            s0 = 0.5 * (f0v + f0v_prev)
            dI01 += s0 * dxf1
            dI02 += s0 * dxf2
            sa1 = 0.5 * (fa1v + fa1v_prev)
            sa2 = 0.5 * (fa2v + fa2v_prev)
            dIa11 += sa1 * dxf1
            dIa12 += sa1 * dxf2
            dIa21 += sa2 * dxf1
            dIa22 += sa2 * dxf2
            first = False
        I0 += hx * (f0v + f0v_prev)
        Ia1 += hx * (fa1v + fa1v_prev)
        Ia2 += hx * (fa2v + fa2v_prev)
        if 0.0 <= x[k] <= L:
            p0v = rho * (0.5 * (uf * uf - uk * uk) + I0)
            du = uk * iH
            dp1 = rho * (uf * duf[0] - uk * du * p1k + dI01)
            dp2 = rho * (uf * duf[1] - uk * du * p2k + dI02)
            dp3 = rho * (uf * duf[2] - uk * P1k * iH + dI03)
            dp4 = rho * (uf * duf[3] - uk * P2k * iH + dI04)
            bx = x[k] - L1
            d = xb_prev - x[k]
            pa1 = rho * Ia1
            pa2 = rho * Ia2
            ra11, ra12, ra21, ra22 = rho * dIa11, rho * dIa12, rho * dIa21, rho * dIa22
            if d > 0.0:
                hd = 0.5 * d
                hb = hd * bx
                hbp = hd * bxp
                dF11 += hb * dp1 + hbp * q1
                dF12 += hb * dp2 + hbp * q2
                dF13 += hb * dp3 + hbp * q3
                dF14 += hb * dp4 + hbp * q4
                dF21 += hd * (dp1 + q1)
                dF22 += hd * (dp2 + q2)
                dF23 += hd * (dp3 + q3)
                dF24 += hd * (dp4 + q4)
                # Fa_(ik) = int pa_k phi_i
                dA111 += hb * ra11 + hbp * qa11p
                dA112 += hb * ra12 + hbp * qa12p
                dA121 += hb * ra21 + hbp * qa21p
                dA122 += hb * ra22 + hbp * qa22p
                dA211 += hd * (ra11 + qa11p)
                dA212 += hd * (ra12 + qa12p)
                dA221 += hd * (ra21 + qa21p)
                dA222 += hd * (ra22 + qa22p)
                if dxb1 != 0.0 or dxb2 != 0.0:      # the first body cell ends at x_FS
                    s0a = 0.5 * (p0v * bx + q0p * bxp)
                    s0b = 0.5 * (p0v + q0p)
                    dF11 += s0a * dxb1
                    dF12 += s0a * dxb2
                    dF21 += s0b * dxb1
                    dF22 += s0b * dxb2
                    ta1 = 0.5 * (pa1 * bx + qa1p * bxp)
                    ta2 = 0.5 * (pa2 * bx + qa2p * bxp)
                    tb1 = 0.5 * (pa1 + qa1p)
                    tb2 = 0.5 * (pa2 + qa2p)
                    dA111 += ta1 * dxb1
                    dA112 += ta1 * dxb2
                    dA121 += ta2 * dxb1
                    dA122 += ta2 * dxb2
                    dA211 += tb1 * dxb1
                    dA212 += tb1 * dxb2
                    dA221 += tb2 * dxb1
                    dA222 += tb2 * dxb2
            dxb1 = dxb2 = 0.0
            q1, q2, q3, q4 = dp1, dp2, dp3, dp4
            q0p = p0v
            qa1p, qa2p = pa1, pa2
            qa11p, qa12p, qa21p, qa22p = ra11, ra12, ra21, ra22
            bxp = bx
            xb_prev = x[k]
        f0p1, f0p2, f0p3, f0p4 = df1, df2, df3, df4
        f0v_prev = f0v
        fa1p1, fa1p2, fa2p1, fa2p2 = g11, g12, g21, g22
        fa1v_prev, fa2v_prev = fa1v, fa2v
        x_prev = x[k]
    dF[0, 0], dF[0, 1], dF[0, 2], dF[0, 3] = -h * dF11, -h * dF12, -h * dF13, -h * dF14
    dF[1, 0], dF[1, 1], dF[1, 2], dF[1, 3] = -h * dF21, -h * dF22, -h * dF23, -h * dF24
    dFa[0, 0], dFa[0, 1], dFa[1, 0], dFa[1, 1] = -h * dA111, -h * dA112, -h * dA121, -h * dA122
    dFa[2, 0], dFa[2, 1], dFa[3, 0], dFa[3, 1] = -h * dA211, -h * dA212, -h * dA221, -h * dA222


@kernel
def derived_for(fl, aw):
    """True where ``rate_jacobian`` is derived: the flow inlet, the ``poiseuille`` or ``none``
    viscous term, no supraglottal load."""
    return aw[0] == 0.0 and int(fl[FL_VISC]) < 2 and fl[FL_RSUPRA] == 0.0 and fl[FL_LSUPRA] == 0.0


@kernel(by_address=True)
def rate_jacobian(y, P_static, fl, x, phi, Phi, c, M, B, K, ct, aw, res, Hbuf, dy, Qin, Qin_dot, J):
    """J = d(dy/dt)/dy (4 x 4) of the flow inlet at the state ``y``, right after ``model.derivative``
    was called there with the same drive (``Qin``, ``Qin_dot`` [m^2/s, m^2/s^2], ``P_static`` [Pa])
    and the model's arrays: it reads the ``res``, ``Hbuf`` and ``dy`` that call left (the phase it
    decided included).  Returns False, leaving ``J`` as it was, where the Jacobian is not derived
    (another inlet, the laplacian viscous term, a supraglottal load): difference the rate there."""
    if not derived_for(fl, aw):
        return False
    V1, V2, Vd1, Vd2 = y[0], y[1], y[2], y[3]
    g = res[R_G]
    xm = res[R_XMIN]
    L1 = c[GC_L1]
    h = fl[FL_H]
    dxm1 = throat_shift(V1, xm, c)
    dF = np.zeros((2, 4))
    dFa = np.zeros((4, 2))
    if res[R_OPEN] != 0.0:
        open_flow_jacobian(V1, V2, Vd1, Vd2, Qin, Qin_dot, fl, x, phi, Phi, c, g, xm, res[R_XFS], dxm1, Hbuf,
                           dF, dFa)
    elif fl[FL_STATIC] > 0.0 and P_static != 0.0 and xm > 0.0:
        # the static pressure on [0, x_min]: F0 = -h P_static int_0^x_min (x - L1, 1) dx
        dF[0, 0] = -h * P_static * (min(xm, c[GC_L]) - L1) * dxm1
        dF[1, 0] = -h * P_static * dxm1
    # the contact force -F_H [x_min - L1, 1], F_H(delta = -g), dg/dV = -[x_min - L1, 1]
    FH = res[D_FH]
    delta = -g if g < 0.0 else 0.0
    kH = contact_slope(delta, int(ct[CT_LAW]), ct[CT_KH], ct[CT_ESTAR], ct[CT_DEPTH])
    arm = xm - L1
    dFH1 = kH * arm
    dFH2 = kH
    dr = np.empty((2, 4))
    for j in range(4):
        dr[0, j] = dF[0, j]
        dr[1, j] = dF[1, j]
    dr[0, 0] -= dFH1 * arm + FH * dxm1
    dr[0, 1] -= dFH2 * arm
    dr[1, 0] -= dFH1
    dr[1, 1] -= dFH2
    for i in range(2):
        for j in range(2):
            dr[i, j] -= K[i, j]
            dr[i, 2 + j] -= B[i, j]
    a1 = dy[2]
    a2 = dy[3]
    for j in range(2):      # (dFa/dV_j) a: Fa's (i, k) entry at dFa[2 i + k]
        dr[0, j] += dFa[0, j] * a1 + dFa[1, j] * a2
        dr[1, j] += dFa[2, j] * a1 + dFa[3, j] * a2
    a11 = M[0, 0] - res[R_FA]
    a12 = M[0, 1] - res[R_FA + 1]
    a21 = M[1, 0] - res[R_FA + 2]
    a22 = M[1, 1] - res[R_FA + 3]
    det = a11 * a22 - a12 * a21
    for j in range(4):
        J[0, j] = 1.0 if j == 2 else 0.0
        J[1, j] = 1.0 if j == 3 else 0.0
        J[2, j] = (a22 * dr[0, j] - a12 * dr[1, j]) / det
        J[3, j] = (a11 * dr[1, j] - a21 * dr[0, j]) / det
    return True


@kernel
def evaluate_jacobian(y, U0, QF, ps2, ps1, phase, m, res, Hbuf, pbuf, dy, J):
    """``model.evaluate`` at the steady drive U0 [m/s] (t = 0) into ``dy``, then its Jacobian into
    ``J`` by ``rate_jacobian``; returns what that returns (False: J not filled)."""
    evaluate(y, 0.0, U0, 0.0, QF, ps2, ps1, phase, m, res, Hbuf, pbuf, dy)
    fl, x, a_rest, phi, Phi, c, M, B, K, ct, aw = m
    return rate_jacobian(y, static_psub(ps2, ps1, U0), fl, x, phi, Phi, c, M, B, K, ct, aw, res, Hbuf, dy,
                         U0 * QF, 0.0, J)


def state_jacobian(model, y, U0: float, phase: int = -1):
    """(dy/dt, d(dy/dt)/dy) of the flow inlet's model at the state ``y`` and steady U0 [m/s]
    (``Model.rate``'s numbers and their analytic Jacobian, 4 x 4 [SI]); the Jacobian is None
    where it is not derived (see ``rate_jacobian``)."""
    y = np.ascontiguousarray(y, dtype=float)
    n = model.geometry.x.shape[0]
    res, Hbuf, pbuf = np.zeros(D_SIZE), np.empty(n), np.empty((4, n))
    dy, J = np.empty(model.n_state), np.empty((4, 4))
    c2, c1 = model.static_psub_coef
    ok = evaluate_jacobian(y, U0, model.flow_factor, c2, c1, phase, model.kernel_args(), res, Hbuf, pbuf, dy, J)
    return dy, (J if ok else None)
