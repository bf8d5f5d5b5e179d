"""Quasi-1D unsteady viscous incompressible flow (seed eqs. 4-9) and its generalized forces.

Continuity (eq. 5), dH/dt + d(Hu)/dx = 0, fixes the flow rate per unit depth at every x for a
given wall motion: with H = H0 - a_rest - phi . V,

    Q(x, t) = U0 QF + Phi(x) . V'        (Phi = integral of phi from the inlet)
    u = Q / H,   du/dt = (Q' + u phi . V') / H,   Q' = U0' QF + Phi . V''.

QF = ``Model.flow_factor`` is the rest channel height at the point whose velocity U0 is (H0 at the
inlet, H0 - a(0) at the body's leading edge; ``FluidParams.U0_reference``).

Momentum (eq. 4) is integrated from the separation point x_FS, where p = 0 (eq. 7), upstream:

    p(x) = rho [ (u_FS^2 - u^2)/2 + int_x^xFS (du/dt + k_P nu u / H^2) dx' ] - rho nu (u_x(FS) - u_x(x))

The convective term is discretised as the upwind difference of the conservative flux u^2/2,
which telescopes exactly into the Bernoulli difference; the remaining integrals use the
trapezoid rule on the grid with a partial cell at x_FS.  The viscous term is chosen by
``FluidParams.viscous``: ``poiseuille`` (k_P nu u/H^2, the loss of eq. 6, default: the steady state
of the unsteady model is then exactly the seed's initial condition eq. 6), ``laplacian``
(nu u_xx as printed in eq. 4), ``both`` or ``none``.  k_P = ``poiseuille_coefficient`` is 12 as
printed in eq. (6); since H is the half-height of the symmetric channel, fully developed Poiseuille
flow between the two folds (height 2H) would give k_P = 3.

The pressure is linear in the accelerations V'': p = p0(V, V') + p_a(V) . V''.  The kernel
returns both parts of the generalized forces of eq. (3), Q_j = -h int_0^L p phi_j dx (lift
j = 2: F1 + F2 of eq. 9; rotation j = 1: l (F2 - F1)), so that the solver can move the air's
added mass to the left-hand side and stay explicit without a lag.

While the glottis is closed (g below the closure gap) there is no flow and no aerodynamic force,
except, if switched on, a static subglottal pressure on the fold upstream of the contact point.

Airways (``airways.py``).  The pressure is linear in dQ_in/dt too: the kernel returns that part as
a third acceleration column (the air column's inertance rho int_x^xFS dx/H, and its forces), so
the solver can make Q_in a state.  A supraglottal load sets the pressure at the separation point,

    p_FS = R_supra U_FS + L_supra dU_FS/dt,    U_FS = 2 h Q(x_FS),
    dQ(x_FS)/dt = Q_in' + Phi(x_FS) . V'' + (phi(x_FS) . V') dx_FS/dt,

with dx_FS/dt from differentiating H(x_FS) = eta g (eq. 8); downstream of x_FS the pressure is
p_FS, which then also loads the body there.  With R_supra = L_supra = 0 this is the seed's p = 0.
"""
from __future__ import annotations

import numpy as np
from .kernel import kernel

from .geometry import GC_H0, GC_L, GC_L1, GC_XJ, basis_integral, separation, surface, throat

VISCOUS_CODES = {"none": 0, "poiseuille": 1, "laplacian": 2, "both": 3}

# fluid coefficient vector for the kernels
FL_RHO, FL_NU, FL_ETA, FL_VISC, FL_H, FL_GC, FL_STATIC, FL_KPOIS = 0, 1, 2, 3, 4, 5, 6, 7
FL_RSUPRA, FL_LSUPRA = 8, 9   # supraglottal resistance [Pa s/m^3] and inertance [kg/m^4]
FL_SLIP = 10                  # slip length 3 lambda of the Poiseuille loss [m] (0: continuum)
FL_SIZE = 11

# result vector of aero_forces
R_F0 = 0        # 2: generalized force without the acceleration part [N m, N]
R_FA = 2        # 4: d(generalized force)/dV'' row-major (j, k)
R_G = 6         # minimum half-gap g [m]
R_XMIN = 7      # position of the minimum [m]
R_XFS = 8       # separation point [m]
R_PSUB0 = 9     # inlet (subglottal) pressure without the acceleration part [Pa]
R_PSUBA = 10    # 2: its dependence on V''
R_QMIN = 12     # flow rate per unit depth through the narrowest point [m^2/s]
R_OPEN = 13     # 1 if the glottis is open
R_FQ = 14       # 2: d(generalized force)/dQ_in' [N m, N per m^2/s^2]
R_PSUBQ = 16    # dP_sub/dQ_in': inertance from the inlet to x_FS (plus the supraglottal one) [kg/m^3]
R_QFS = 17      # flow rate per unit depth at the separation point [m^2/s]
R_PFS0 = 18     # pressure at the separation point without the acceleration parts [Pa]
R_PFSA = 19     # 2: its dependence on V''
R_PFSQ = 21     # its dependence on Q_in'
R_DPDQ = 22     # d(P_sub part without accelerations)/dQ_in: the flow resistance per unit depth [Pa s/m^2]
R_SIZE = 23


@kernel(literal=("qparts",))
def aero_forces(V1, V2, Vd1, Vd2, Qin, Qin_dot, P_static, phase, fl, x, a_rest, phi, Phi, c, res, Hbuf, pbuf,
                qparts=True):
    """Fill ``res`` (length R_SIZE) with the aerodynamic loads for the state (V, V').

    ``Qin`` the inlet flow rate per unit depth (U0 QF for the flow inlet, QF = ``Model.flow_factor``) and ``Qin_dot`` its known
    time derivative [m^2/s, m^2/s^2] (0 when the solver solves for it with the parts R_FQ, R_PSUBQ,
    R_PFSQ and the pressure row pbuf[3]); ``P_static`` the static
    subglottal pressure used while closed [Pa]; ``phase`` 1 forces the open-glottis formulas,
    0 the closed ones, -1 decides from g against the closure gap (a solver freezes the phase
    within a step and locates the switch as an event); ``fl`` the fluid vector; grid arrays from
    ChannelGeometry; ``Hbuf`` a work array of the grid's length; ``pbuf`` (4, N) receives the
    pressure on the grid as p0, the two V'' parts and the Q_in' part (p_FS downstream of x_FS).
    ``qparts`` False skips the Q_in' parts that only a solver with Q_in as a state needs (R_FQ,
    R_PSUBQ, R_DPDQ and pbuf[3] upstream of x_FS stay 0; the flow inlet's solver, about 1.2x faster);
    every other output is the same bit for bit.
    """
    n = x.shape[0]
    rho = fl[FL_RHO]
    nu = fl[FL_NU]
    eta = fl[FL_ETA]
    visc = int(fl[FL_VISC])
    kp = fl[FL_KPOIS]
    sl = fl[FL_SLIP]
    h = fl[FL_H]
    L1 = c[GC_L1]
    L = c[GC_L]
    H0 = c[GC_H0]
    for i in range(R_SIZE):
        res[i] = 0.0
    g, xm = throat(V1, V2, c)
    res[R_G] = g
    res[R_XMIN] = xm
    is_open = g > fl[FL_GC] if phase < 0 else phase == 1
    if g <= 1e-3 * fl[FL_GC] or g <= 1e-12:
        is_open = False   # never evaluate the flow through a shut or overlapping channel
    if not is_open:
        # closed glottis: no flow; optional static pressure upstream of the contact point
        res[R_XFS] = xm
        res[R_OPEN] = 0.0
        for k in range(n):
            pbuf[0, k] = 0.0
            pbuf[1, k] = 0.0
            pbuf[2, k] = 0.0
            pbuf[3, k] = 0.0
        if fl[FL_STATIC] > 0.0 and P_static != 0.0:
            res[R_PSUB0] = P_static
            F1 = 0.0
            F2 = 0.0
            for k in range(n - 1):
                xa = max(x[k], 0.0)
                xb = min(x[k + 1], xm)
                if xb <= xa:
                    continue
                # integral of phi over [xa, xb] on the body: phi = (x - L1, 1)
                F1 += ((xb - L1) ** 2 - (xa - L1) ** 2) / 2
                F2 += xb - xa
            for k in range(n):
                if 0.0 <= x[k] <= xm:
                    pbuf[0, k] = P_static
            res[R_F0] = -h * P_static * F1
            res[R_F0 + 1] = -h * P_static * F2
        return
    res[R_OPEN] = 1.0
    for k in range(n):
        Hbuf[k] = H0 - a_rest[k] - phi[0, k] * V1 - phi[1, k] * V2
    xfs = separation(V1, V2, g, xm, eta, x, Hbuf, c)
    res[R_XFS] = xfs
    # last node at or before the separation point
    kf = n - 1
    while kf > 0 and x[kf] > xfs:
        kf -= 1
    # values at the separation point (linear interpolation of phi, Phi; H exact)
    if kf < n - 1:
        t = (xfs - x[kf]) / (x[kf + 1] - x[kf])
        Hf = H0 - surface(xfs, V1, V2, c)[0]
        ph1 = (1 - t) * phi[0, kf] + t * phi[0, kf + 1]
        ph2 = (1 - t) * phi[1, kf] + t * phi[1, kf + 1]
        Ph1 = (1 - t) * Phi[0, kf] + t * Phi[0, kf + 1]
        Ph2 = (1 - t) * Phi[1, kf] + t * Phi[1, kf + 1]
    else:
        Hf = Hbuf[n - 1]
        ph1, ph2 = phi[0, n - 1], phi[1, n - 1]
        Ph1, Ph2 = Phi[0, n - 1], Phi[1, n - 1]
    Qf = Qin + Ph1 * Vd1 + Ph2 * Vd2
    uf = Qf / Hf
    f0_prev = (Qin_dot + uf * (ph1 * Vd1 + ph2 * Vd2)) / Hf
    if visc == 1 or visc == 3:
        f0_prev += kp * nu * uf / (Hf * (Hf + sl))
    fa1_prev = Ph1 / Hf
    fa2_prev = Ph2 / Hf
    fq_prev = 0.0
    fr_prev = 0.0
    if qparts:
        fq_prev = 1.0 / Hf
        fr_prev = (ph1 * Vd1 + ph2 * Vd2) / (Hf * Hf)
        if visc == 1 or visc == 3:
            fr_prev += kp * nu / (Hf * Hf * (Hf + sl))
    # supraglottal load: p_FS = R U_FS + L dU_FS/dt (U_FS = 2 h Q_FS), split like p
    Rs = fl[FL_RSUPRA]
    Ls = fl[FL_LSUPRA]
    supra = Rs != 0.0 or Ls != 0.0
    pfs0 = 0.0
    pfsa1 = 0.0
    pfsa2 = 0.0
    pfsq = 0.0
    if supra:
        pfs0 = Rs * 2.0 * h * Qf
        if Ls != 0.0:
            xfs_dot = 0.0
            dsf = surface(xfs, V1, V2, c)[1]
            if kf < n - 1 and dsf < 0.0:
                # d/dt of H(x_FS) = eta g with dg/dt = -phi(x_min) . V' (envelope) and dH/dt = -phi . V'
                xfs_dot = (eta * ((xm - L1) * Vd1 + Vd2) - (ph1 * Vd1 + ph2 * Vd2)) / dsf
            pfs0 += Ls * 2.0 * h * (Qin_dot + (ph1 * Vd1 + ph2 * Vd2) * xfs_dot)
            pfsa1 = Ls * 2.0 * h * Ph1
            pfsa2 = Ls * 2.0 * h * Ph2
            pfsq = Ls * 2.0 * h
    # downstream of x_FS the pressure is p_FS (0 without a supraglottal load); upstream the
    # loop below writes every node
    for k in range(kf + 1, n):
        pbuf[0, k] = pfs0
        pbuf[1, k] = pfsa1
        pbuf[2, k] = pfsa2
        pbuf[3, k] = pfsq
    res[R_QFS] = Qf
    res[R_PFS0] = pfs0
    res[R_PFSA] = pfsa1
    res[R_PFSA + 1] = pfsa2
    res[R_PFSQ] = pfsq
    uxf = 0.0
    if visc >= 2:
        dsf = surface(xfs, V1, V2, c)[1]
        uxf = (ph1 * Vd1 + ph2 * Vd2) / Hf + Qf * dsf / (Hf * Hf)
    x_prev = xfs
    I0 = 0.0
    Ia1 = 0.0
    Ia2 = 0.0
    F01 = 0.0
    F02 = 0.0
    Fa11 = 0.0
    Fa12 = 0.0
    Fa21 = 0.0
    Fa22 = 0.0
    Iq = 0.0
    Ir = 0.0
    Fq1 = 0.0
    Fq2 = 0.0
    qq1_prev = 0.0
    qq2_prev = 0.0
    # body-force trapezoid: carry the previous node's p*phi (0 at the separation point)
    q01_prev = 0.0
    q02_prev = 0.0
    qa11_prev = 0.0
    qa12_prev = 0.0
    qa21_prev = 0.0
    qa22_prev = 0.0
    xb_prev = min(xfs, L)
    if supra and 0.0 <= xfs <= L:
        # p = p_FS at the separation point, and on the body downstream of it
        bf = xfs - L1
        q01_prev, q02_prev = pfs0 * bf, pfs0
        qa11_prev, qa12_prev, qa21_prev, qa22_prev = pfsa1 * bf, pfsa2 * bf, pfsa1, pfsa2
        qq1_prev, qq2_prev = pfsq * bf, pfsq
        I1 = ((L - L1) ** 2 - bf * bf) / 2
        I2 = L - xfs
        F01 += pfs0 * I1
        F02 += pfs0 * I2
        Fa11 += pfsa1 * I1
        Fa12 += pfsa2 * I1
        Fa21 += pfsa1 * I2
        Fa22 += pfsa2 * I2
        Fq1 += pfsq * I1
        Fq2 += pfsq * I2
    for k in range(kf, -1, -1):
        Hk = Hbuf[k]
        p1k = phi[0, k]
        p2k = phi[1, k]
        Qk = Qin + Phi[0, k] * Vd1 + Phi[1, k] * Vd2
        dx = x_prev - x[k]
        if qparts:
            # the same terms with two divisions instead of eight (the divisions dominate the
            # cost of a node; equal to the flow inlet's lines below up to rounding)
            fq = 1.0 / Hk
            wk = p1k * Vd1 + p2k * Vd2
            uk = Qk * fq
            f0 = (Qin_dot + uk * wk) * fq
            fr = wk * fq * fq
            if visc == 1 or visc == 3:
                vk = kp * nu * fq / (Hk + sl)
                f0 += uk * vk
                fr += fq * vk
            fa1 = Phi[0, k] * fq
            fa2 = Phi[1, k] * fq
            Iq += 0.5 * (fq + fq_prev) * dx
            Ir += 0.5 * (fr + fr_prev) * dx
        else:
            uk = Qk / Hk
            f0 = (Qin_dot + uk * (p1k * Vd1 + p2k * Vd2)) / Hk
            if visc == 1 or visc == 3:
                f0 += kp * nu * uk / (Hk * (Hk + sl))
            fa1 = Phi[0, k] / Hk
            fa2 = Phi[1, k] / Hk
            fq = 0.0
            fr = 0.0
        I0 += 0.5 * (f0 + f0_prev) * dx
        Ia1 += 0.5 * (fa1 + fa1_prev) * dx
        Ia2 += 0.5 * (fa2 + fa2_prev) * dx
        p0 = rho * (0.5 * (uf * uf - uk * uk) + I0)
        if visc >= 2:
            dsk = surface(x[k], V1, V2, c)[1]
            uxk = (p1k * Vd1 + p2k * Vd2) / Hk + Qk * dsk / (Hk * Hk)
            p0 -= rho * nu * (uxf - uxk)
        pa1 = rho * Ia1
        pa2 = rho * Ia2
        pq = rho * Iq + pfsq if qparts else 0.0
        if supra:
            p0 += pfs0
            pa1 += pfsa1
            pa2 += pfsa2
        pbuf[0, k] = p0
        pbuf[1, k] = pa1
        pbuf[2, k] = pa2
        pbuf[3, k] = pq
        # body integral over [x_k, xb_prev] if x_k lies on the body
        if 0.0 <= x[k] <= L:
            bx = x[k] - L1   # phi on the body: (x - L1, 1)
            q01 = p0 * bx
            q02 = p0
            qa11 = pa1 * bx
            qa12 = pa2 * bx
            qa21 = pa1
            qa22 = pa2
            qq1 = pq * bx
            qq2 = pq
            d = xb_prev - x[k]
            if d > 0.0:
                F01 += 0.5 * (q01 + q01_prev) * d
                F02 += 0.5 * (q02 + q02_prev) * d
                Fa11 += 0.5 * (qa11 + qa11_prev) * d
                Fa12 += 0.5 * (qa12 + qa12_prev) * d
                Fa21 += 0.5 * (qa21 + qa21_prev) * d
                Fa22 += 0.5 * (qa22 + qa22_prev) * d
                if qparts:
                    Fq1 += 0.5 * (qq1 + qq1_prev) * d
                    Fq2 += 0.5 * (qq2 + qq2_prev) * d
            qq1_prev, qq2_prev = qq1, qq2
            q01_prev, q02_prev = q01, q02
            qa11_prev, qa12_prev, qa21_prev, qa22_prev = qa11, qa12, qa21, qa22
            xb_prev = x[k]
        f0_prev, fa1_prev, fa2_prev = f0, fa1, fa2
        fq_prev, fr_prev = fq, fr
        x_prev = x[k]
        if k == 0:
            res[R_PSUB0] = p0
            res[R_PSUBA] = pa1
            res[R_PSUBA + 1] = pa2
            res[R_PSUBQ] = pq
            if qparts:
                res[R_DPDQ] = rho * (uf / Hf - uk / Hk + Ir) + Rs * 2.0 * h
    Pm1, Pm2 = basis_integral(xm, c)
    Qmin = Qin + Pm1 * Vd1 + Pm2 * Vd2
    res[R_F0] = -h * F01
    res[R_F0 + 1] = -h * F02
    res[R_FA] = -h * Fa11
    res[R_FA + 1] = -h * Fa12
    res[R_FA + 2] = -h * Fa21
    res[R_FA + 3] = -h * Fa22
    res[R_QMIN] = Qmin
    if qparts:
        res[R_FQ] = -h * Fq1
        res[R_FQ + 1] = -h * Fq2


@kernel(lazy=True)
def aero_forces_q(V1, V2, Vd1, Vd2, Qin, Qin_dot, P_static, phase, fl, x, a_rest, phi, Phi, c, res, Hbuf, pbuf):
    """``aero_forces`` with the Q_in' parts (``qparts`` True), for the airway inlets' solvers.

    Lazy (``kernel_lazy.py``): a compiled caller compiles it on the first call that runs, so a
    command on the flow inlet never compiles this second specialisation of the flow."""
    aero_forces(V1, V2, Vd1, Vd2, Qin, Qin_dot, P_static, phase, fl, x, a_rest, phi, Phi, c, res, Hbuf, pbuf, True)


def steady_pressure_eq6(geometry, fluid, U0: float, V=(0.0, 0.0), x=None, slip: float = 0.0) -> np.ndarray:
    """Reference steady pressure of eq. (6) [Pa] at the points ``x`` (default: the grid).

    Evaluated independently of the kernel: the exact surface, scipy's adaptive quadrature for
    the Poiseuille loss k_P rho nu Q int_x^xFS dx/H^3 with Q = U0 times the rest height at the
    point ``fluid.U0_reference`` names, and p = 0 downstream of x_FS.  ``slip`` [m], the slip
    length 3 lambda of the airway inlets' rarefaction correction, replaces 1/H^3 by 1/(H^2 (H + slip)).
    """
    from scipy.integrate import quad

    V = np.asarray(V, dtype=float)
    x = geometry.x if x is None else np.asarray(x, dtype=float)
    c = geometry.coef
    H0 = geometry.H0
    xfs = geometry.separation_point(V, fluid.eta)
    Hf = H0 - surface(xfs, V[0], V[1], c)[0]
    Q = U0 * geometry.reference_height(getattr(fluid, "U0_reference", "inlet"))
    out = np.zeros_like(x)
    for i, xi in enumerate(x):
        if xi >= xfs:
            continue
        H = H0 - surface(xi, V[0], V[1], c)[0]
        p = 0.5 * fluid.rho * (Q**2 / Hf**2 - Q**2 / H**2)
        if fluid.viscous in ("poiseuille", "both"):
            breaks = [b for b in (0.0, c[GC_XJ], c[GC_L]) if xi < b < xfs]
            def integrand(s):
                Hs = H0 - surface(s, V[0], V[1], c)[0]
                return 1.0 / (Hs * Hs * (Hs + slip))
            val = quad(integrand, xi, xfs,
                       points=breaks or None, limit=200, epsabs=0, epsrel=1e-10)[0]
            p += fluid.poiseuille_coefficient * fluid.rho * fluid.nu * Q * val
        out[i] = p
    return out
