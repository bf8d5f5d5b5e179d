"""The assembled model shared by the nonlinear solver and the threshold finder.

``Model.from_params`` builds geometry, structure, flow grid and contact data once; both solvers
call the same compiled ``derivative`` (state -> state rate) so the linearisation can never drift
from what the time integrator integrates.

State vector y = [V1, V2, V1', V2'] (rotation [rad], lift [m] and their rates) for the flow
inlet; the airway inlets append the inlet flow rate per unit depth Q_in [m^2/s] (``pressure``) and
the subglottal pressure P_sub [Pa] (``cavity``): ``Model.n_state`` is 4, 5 or 6.  See ``airways.py``
for the equations.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from .kernel import kernel

from . import flow
from .contact import CONTACT_LAW_CODES, contact_constants, force_and_stress
from .flow import (FL_ETA, FL_GC, FL_H, FL_KPOIS, FL_LSUPRA, FL_NU, FL_RHO, FL_RSUPRA, FL_SIZE, FL_STATIC,
                   FL_VISC, R_DPDQ, R_F0, R_FA, R_FQ, R_G, R_OPEN, R_PFS0, R_PFSA, R_PFSQ, R_PSUB0, R_PSUBA,
                   R_PSUBQ, R_XMIN, VISCOUS_CODES, aero_forces, aero_forces_q)
from .geometry import GC_A1, GC_A2, GC_L1, GC_XJ, ChannelGeometry, FoldShape, basis_integral
from .params import ModelParams
from .structure import Structure

# contact vector for the kernels
CT_KH, CT_ESTAR, CT_LAW, CT_DEPTH = 0, 1, 2, 3
CT_SIZE = 4

# airway vector for the kernels
AW_INLET, AW_KCAV, AW_RSUB, AW_LSUB = 0, 1, 2, 3   # inlet code; rho c^2 / V_sub [Pa/m^3]; R_sub; L_sub
AW_SIZE = 4
INLET_CODES = {"flow": 0, "cavity": 1, "pressure": 2}
#: length of the state vector for each inlet
N_STATE = {"flow": 4, "pressure": 5, "cavity": 6}

# extra outputs of derivative() appended after the flow results
D_FH = flow.R_SIZE          # contact force [N]
D_STRESS = flow.R_SIZE + 1  # contact stress [Pa]
D_PSUB = flow.R_SIZE + 2    # subglottal pressure P_sub at x = -L0 [Pa]
D_QDOT = flow.R_SIZE + 3    # dQ_in/dt [m^2/s^2]
D_TAU = flow.R_SIZE + 4     # relaxation time of Q_in, inertance / resistance [s] (inf if not a state)
D_PFS = flow.R_SIZE + 5     # pressure at the separation point p_FS [Pa]
D_SIZE = flow.R_SIZE + 6


@kernel(inline="always")
def derivative(y, Qin, Qin_dot, P_static, phase, fl, x, a_rest, phi, Phi, c, M, B, K, ct, aw, res, Hbuf, pbuf,
               dy):
    """dy/dt of M V'' + B V' + K V = Q_aero + Q_contact (and the airway states); fills ``res``
    (length D_SIZE) too.

    The aerodynamic force is Q_aero = F0 + Fa V'' (+ Fq Q_in'), so the air's added mass is solved
    with the structure: (M - Fa) V'' = F0 + Q_contact - B V' - K V.

    Flow inlet (aw[AW_INLET] = 0): ``Qin``, ``Qin_dot`` the imposed inlet flow per unit depth and
    its rate [m^2/s, m^2/s^2], ``P_static`` the closed-phase static pressure [Pa].  Cavity: ``Qin``
    is the source flow per unit depth U_source / 2h, Q_in = y[4], P_sub = y[5].  Pressure: Q_in =
    y[4], ``P_static`` is the lung pressure P_lung [Pa].  For these two, while open, V'' and Q_in'
    are solved together with the inlet condition (a 3x3 linear system, by its Schur complement).
    """
    V1, V2, Vd1, Vd2 = y[0], y[1], y[2], y[3]
    inlet = int(aw[AW_INLET])
    if inlet == 0:
        # the flow inlet's solver never reads the Q_in' parts: skip them (same results, faster)
        aero_forces(V1, V2, Vd1, Vd2, Qin, Qin_dot, P_static, phase, fl, x, a_rest, phi, Phi, c, res, Hbuf, pbuf,
                    False)
    else:
        P_closed = y[5] if inlet == 1 else P_static
        aero_forces_q(V1, V2, Vd1, Vd2, y[4], 0.0, P_closed, phase, fl, x, a_rest, phi, Phi, c, res, Hbuf, pbuf)
    g = res[R_G]
    xc = res[R_XMIN]
    delta = -g if g < 0.0 else 0.0
    A = c[GC_A1] if xc < c[GC_XJ] else c[GC_A2]
    radius = 1.0 / (2.0 * abs(A)) if A != 0.0 else 0.0
    FH, stress = force_and_stress(delta, int(ct[CT_LAW]), ct[CT_KH], ct[CT_ESTAR], ct[CT_DEPTH], radius)
    res[D_FH] = FH
    res[D_STRESS] = stress
    r1 = res[R_F0] - FH * (xc - c[GC_L1]) - B[0, 0] * Vd1 - B[0, 1] * Vd2 - K[0, 0] * V1 - K[0, 1] * V2
    r2 = res[R_F0 + 1] - FH - B[1, 0] * Vd1 - B[1, 1] * Vd2 - K[1, 0] * V1 - K[1, 1] * V2
    a11 = M[0, 0] - res[R_FA]
    a12 = M[0, 1] - res[R_FA + 1]
    a21 = M[1, 0] - res[R_FA + 2]
    a22 = M[1, 1] - res[R_FA + 3]
    det = a11 * a22 - a12 * a21
    dy[0] = Vd1
    dy[1] = Vd2
    if inlet == 0 or res[R_OPEN] == 0.0:
        dy[2] = (a22 * r1 - a12 * r2) / det
        dy[3] = (a11 * r2 - a21 * r1) / det
        res[D_QDOT] = Qin_dot if inlet == 0 else 0.0
        res[D_TAU] = np.inf
        if inlet == 0:
            res[D_PSUB] = res[R_PSUB0] + res[R_PSUBA] * dy[2] + res[R_PSUBA + 1] * dy[3]
            res[D_PFS] = res[R_PFS0] + res[R_PFSA] * dy[2] + res[R_PFSA + 1] * dy[3]
        else:
            # closed: no flow through the contact; the fold's motion upstream of it displaces
            # Q_in = -Phi(x_min) . V' into the airway (y[4] is set to it at the events)
            Pm1, Pm2 = basis_integral(xc, c)
            Qin_c = -(Pm1 * Vd1 + Pm2 * Vd2)
            dy[4] = 0.0
            res[D_QDOT] = Qin_c        # reported as Q_in while closed (see simulate.diagnostics)
            if inlet == 1:
                res[D_PSUB] = y[5]
                dy[5] = aw[AW_KCAV] * 2.0 * fl[FL_H] * (Qin - Qin_c)
            else:
                res[D_PSUB] = P_static - 2.0 * fl[FL_H] * aw[AW_RSUB] * Qin_c
            res[D_PFS] = 0.0
            return
    else:
        h2 = 2.0 * fl[FL_H]
        Qin_s = y[4]
        # (M - Fa) V'' - Fq Q' = r  and  PsA . V'' + I Q' = b3 (the inlet condition):
        # V'' = u + w Q' with u = (M - Fa)^-1 r, w = (M - Fa)^-1 Fq, so (I + PsA . w) Q' = b3 - PsA . u
        u1 = (a22 * r1 - a12 * r2) / det
        u2 = (a11 * r2 - a21 * r1) / det
        fq1 = res[R_FQ]
        fq2 = res[R_FQ + 1]
        w1 = (a22 * fq1 - a12 * fq2) / det      # (M - Fa)^-1 Fq
        w2 = (a11 * fq2 - a21 * fq1) / det
        psa1 = res[R_PSUBA]
        psa2 = res[R_PSUBA + 1]
        if inlet == 1:
            inert = res[R_PSUBQ]
            b3 = y[5] - res[R_PSUB0]
            resist = res[R_DPDQ]
        else:
            inert = res[R_PSUBQ] + h2 * aw[AW_LSUB]
            b3 = P_static - h2 * aw[AW_RSUB] * Qin_s - res[R_PSUB0]
            resist = res[R_DPDQ] + h2 * aw[AW_RSUB]
        S = inert + (psa1 * w1 + psa2 * w2)      # effective inertance (Schur complement) [kg/m^3]
        qd = (b3 - (psa1 * u1 + psa2 * u2)) / S
        dy[2] = u1 + w1 * qd
        dy[3] = u2 + w2 * qd
        dy[4] = qd
        res[D_QDOT] = qd
        res[D_TAU] = S / abs(resist) if resist != 0.0 else np.inf
        if inlet == 1:
            res[D_PSUB] = y[5]
        else:
            res[D_PSUB] = P_static - h2 * (aw[AW_RSUB] * Qin_s + aw[AW_LSUB] * qd)
        res[D_PFS] = res[R_PFS0] + res[R_PFSA] * dy[2] + res[R_PFSA + 1] * dy[3] + res[R_PFSQ] * qd
    if inlet == 1:
        # the cavity: dP_sub/dt = rho c^2 / V_sub (U_source - U_in), U = 2 h Q
        dy[5] = aw[AW_KCAV] * 2.0 * fl[FL_H] * (Qin - y[4])


@kernel
def static_psub(ps2, ps1, U0):
    """Steady subglottal pressure of eq. (6) at the rest geometry [Pa] for the inlet velocity U0
    [m/s]: ps2 U0^2 + ps1 U0 (``Model.static_psub_coef``; the flow inlet's pressure while closed)."""
    return ps2 * U0 * U0 + ps1 * U0


@kernel(by_address=True)
def evaluate(y, t, U0a, U0rate, QF, ps2, ps1, phase, m, res, Hbuf, pbuf, dy):
    """``derivative`` at time t for the drive U0(t) = U0a + U0rate t, the model arrays packed as
    ``m`` (Model.kernel_args()) and the closed-phase static pressure ps2 U0^2 + ps1 U0.

    The drive is the inlet velocity U0 [m/s] for the flow and cavity inlets and the lung pressure
    P_lung [Pa] for the pressure inlet.  ``QF`` (``Model.flow_factor`` [m]) converts U0 into the flow rate per unit depth,
    Q = U0 QF: the flow inlet's Q_in and the cavity's source flow use this one factor."""
    fl, x, a_rest, phi, Phi, c, M, B, K, ct, aw = m
    U0 = U0a + U0rate * t
    if aw[AW_INLET] == 2:
        Qin, Qin_dot, P_static = 0.0, 0.0, U0
    else:
        Qin, Qin_dot, P_static = U0 * QF, U0rate * QF, static_psub(ps2, ps1, U0)
    # one call site: ``derivative`` is inlined at numba's IR level (typed and compiled once, here)
    derivative(y, Qin, Qin_dot, P_static, phase, fl, x, a_rest, phi, Phi, c, M, B, K, ct, aw, res, Hbuf, pbuf, dy)


@kernel
def evaluate_rows(Y, drive, index, phase, QF, PS, FL, M, B, K, CT, AW, GEO, X, NX, A_REST, PHI, PHI_INT, COEF,
                    dy_out, psub_out):
    """For each row i: ``evaluate`` at t = 0 for the state Y[i], the steady drive drive[i] and the
    model j = index[i] of the stacked arrays (``model_batch.stack``; one model's: ``_stack_one``; its
    channel the stacked geometry GEO[j]: the first NX nodes of its grid), the rate into dy_out[i] and
    Model.steady_rate's P_sub into psub_out[i]: the numbers of one ``Model.rate`` call per row."""
    n_grid = X.shape[1]
    res = np.zeros(D_SIZE)
    Hbuf = np.empty(n_grid)
    pbuf = np.empty((4, n_grid))
    dy = np.empty(Y.shape[1])
    for i in range(Y.shape[0]):
        j = index[i]
        g = GEO[j]
        n = NX[g]
        m = (FL[j], X[g, :n], A_REST[g, :n], PHI[g], PHI_INT[g], COEF[g], M[j], B[j], K[j], CT[j], AW[j])
        res[:] = 0.0
        evaluate(Y[i], 0.0, drive[i], 0.0, QF[j], PS[j, 0], PS[j, 1], phase, m, res, Hbuf, pbuf, dy)
        for k in range(dy.shape[0]):
            dy_out[i, k] = dy[k]
        psub_out[i] = res[R_PSUB0] if (AW[j][AW_INLET] == 0.0 or res[R_OPEN] != 0.0) else res[D_PSUB]


@kernel
def aero_generalized_force(res, dy):
    """The aerodynamic generalized force F0 + Fa V'' + Fq Q_in' [N m, N] after a ``derivative`` call
    (Fq is zero for the flow inlet, whose Q_in' is part of F0)."""
    if dy.shape[0] == 4:
        return (res[R_F0] + res[R_FA] * dy[2] + res[R_FA + 1] * dy[3],
                res[R_F0 + 1] + res[R_FA + 2] * dy[2] + res[R_FA + 3] * dy[3])
    qd = dy[4]
    return (res[R_F0] + res[R_FA] * dy[2] + res[R_FA + 1] * dy[3] + res[R_FQ] * qd,
            res[R_F0 + 1] + res[R_FA + 2] * dy[2] + res[R_FA + 3] * dy[3] + res[R_FQ + 1] * qd)


def _stack_one(model: Model) -> tuple:
    """``model_batch.stack([model])`` without copies: the arrays of one model as views with a first
    axis of length 1, in the order ``evaluate_rows`` takes them after ``phase``."""
    g, st = model.geometry, model.structure
    return (np.array([model.flow_factor]), np.array([model.static_psub_coef], dtype=float), model.fl[None],
            st.M[None], st.B[None], st.K[None], model.ct[None], model.aw[None], np.zeros(1, dtype=np.int64),
            g.x[None], np.array([g.x.shape[0]], dtype=np.int64), g.a_rest[None], g.phi[None], g.Phi[None],
            np.asarray(g.coef)[None])


@lru_cache(maxsize=1024)
def _geometry(gp, n_body: int, throat_refine: int) -> ChannelGeometry:
    """ChannelGeometry.build, kept for the parameter sets last used: a sweep's points that change
    no geometry (eta, stiffness, the inlet...) share one (its arrays are never written; about
    10 kB each: a row of up to 1024 geometries along the last axes stays cached)."""
    return ChannelGeometry.build(gp, n_body, throat_refine)


@lru_cache(maxsize=1024)
def _structure(gp, sp) -> Structure:
    """Structure.build for the geometry ``gp`` and structure ``sp`` (cached as ``_geometry``)."""
    return Structure.build(FoldShape.from_params(gp), gp, sp)


def static_psub_coefficients(p1: float, p2: float) -> tuple[float, float]:
    """(c2, c1) of the steady subglottal pressure at rest c2 U0^2 + c1 U0 [Pa] from its values p1,
    p2 at U0 = 1 and 2 m/s (``Model.steady_rate`` of the state at rest, static_psub_coef (0, 0))."""
    c2 = (p2 - 2 * p1) / 2.0
    return (c2, p1 - c2)


@dataclass(frozen=True)
class Model:
    """One parameter set assembled for the solvers (all arrays SI)."""
    params: ModelParams
    geometry: ChannelGeometry
    structure: Structure
    fl: np.ndarray
    ct: np.ndarray
    static_psub_coef: tuple[float, float]
    aw: np.ndarray = None

    @property
    def inlet(self) -> str:
        """The subglottal boundary condition: flow, cavity or pressure."""
        return self.params.airways.inlet

    @property
    def n_state(self) -> int:
        """Length of the state vector: 4 (flow inlet), 5 (pressure: + Q_in), 6 (cavity: + Q_in, P_sub)."""
        return N_STATE[self.inlet]

    @classmethod
    def from_params(cls, params: ModelParams) -> "Model":
        params.validate()
        num = params.numerics
        return cls.assemble(params, _geometry(params.geometry, num.n_body, num.throat_refine),
                            _structure(params.geometry, params.structure))

    @classmethod
    def assemble(cls, params: ModelParams, geo: ChannelGeometry, st: Structure,
                 static_psub_coef: tuple[float, float] | None = None) -> "Model":
        """The model of the validated ``params`` with their channel geometry and structure built
        already (``from_params`` builds them; ``physics/perturbed.py`` reuses a model's own where a
        parameter step changes neither, and its ``static_psub_coef`` where the flow is unchanged)."""
        num = params.numerics
        fp = params.fluid
        fl = np.zeros(FL_SIZE)
        fl[FL_RHO], fl[FL_NU], fl[FL_ETA] = fp.rho, fp.nu, fp.eta
        fl[FL_VISC] = VISCOUS_CODES[fp.viscous]
        fl[FL_H] = params.geometry.h
        fl[FL_GC] = num.g_closure
        fl[FL_STATIC] = 1.0 if params.contact.closed_static_pressure else 0.0
        fl[FL_KPOIS] = fp.poiseuille_coefficient
        ap = params.airways
        fl[FL_RSUPRA], fl[FL_LSUPRA] = ap.R_supra, ap.L_supra
        aw = np.zeros(AW_SIZE)
        aw[AW_INLET] = INLET_CODES[ap.inlet]
        aw[AW_KCAV] = fp.rho * ap.c_air ** 2 / ap.V_sub
        aw[AW_RSUB], aw[AW_LSUB] = ap.R_sub, ap.L_sub
        if ap.inlet != "flow":
            # the airway inlets: closure at the small regularisation gap g_min, and P_sub on the
            # fold upstream of the contact while closed (the seed's section 2.4)
            fl[FL_GC] = ap.g_min
            fl[FL_STATIC] = 1.0
            fl[flow.FL_SLIP] = 3.0 * ap.mean_free_path
        ct = np.array([*contact_constants(params.contact, geo.shape.peak_radius(), st.K[1, 1]),
                       CONTACT_LAW_CODES[params.contact.contact_law], params.geometry.h])
        model = cls(params, geo, st, fl, ct, (0.0, 0.0), aw)
        if ap.inlet == "flow":
            if static_psub_coef is None:
                # steady subglottal pressure at rest is c2 U0^2 + c1 U0 (Bernoulli + Poiseuille)
                static_psub_coef = static_psub_coefficients(model.steady_rate(np.zeros(4), 1.0)[1],
                                                            model.steady_rate(np.zeros(4), 2.0)[1])
            object.__setattr__(model, "static_psub_coef", static_psub_coef)
        return model

    # -- helpers shared by the solvers ---------------------------------------------------
    @property
    def flow_factor(self) -> float:
        """The one conversion of U0 [m/s] to the inlet flow rate per unit depth Q = U0 QF [m^2/s].

        QF [m] is the channel half-height at rest at the point ``U0_reference`` names: H0 at the
        inlet (eq. 6's U0 H0), H0 - a(0) at the body's leading edge (eq. 7's u(0) = U0).  It is
        the rest height, not the instantaneous H(x_ref, t): U0 stands for a prescribed flow rate
        (the seed's replica is fed by a mass-flow controller, and eq. 6 writes the loss with a
        constant rate), so the wall motion must not modulate the source.  Both solvers, and any
        airway source flow, use this factor.
        """
        return self.geometry.reference_height(self.params.fluid.U0_reference)

    def kernel_args(self):
        """The model's arrays in the order ``derivative`` takes them after ``phase``."""
        g = self.geometry
        st = self.structure
        return (self.fl, g.x, g.a_rest, g.phi, g.Phi, g.coef, st.M, st.B, st.K, self.ct, self.aw)

    def static_pressure(self, U0: float) -> float:
        """Steady subglottal pressure of eq. (6) at the rest geometry [Pa] (used while closed)."""
        return static_psub.py_func(*self.static_psub_coef, U0)

    def rate(self, y, U0: float, U0_dot: float = 0.0, phase: int = -1) -> np.ndarray:
        """dy/dt for the state y (length ``n_state``) at the drive U0: the inlet velocity [m/s],
        or for the pressure inlet the lung pressure [Pa]."""
        return self._eval(y, U0, U0_dot, phase)[0]

    def rates(self, Y, U0: float, phase: int = -1) -> np.ndarray:
        """``rate`` for each row of the states ``Y`` (k, n_state) at the steady drive U0, in one
        compiled call (the same numbers as k calls of ``rate``)."""
        Y = np.ascontiguousarray(Y, dtype=float)
        k = Y.shape[0]
        out = np.empty_like(Y)
        evaluate_rows(Y, np.full(k, U0, dtype=float), np.zeros(k, dtype=np.int64), phase, *_stack_one(self), out,
                      np.empty(k))
        return out

    def loads(self, y, U0: float, U0_dot: float = 0.0, phase: int = -1, frozen: bool = False) -> dict:
        """Forces and flow quantities at a state: a dict in SI units.

        Keys: ``Vdd`` (accelerations), ``g``, ``x_min``, ``x_FS``, ``P_sub`` (inlet pressure
        including the acceleration part), ``Q_min`` (flow rate per unit depth at the throat),
        ``Q_FS`` (at the separation point), ``p_FS``, ``Qin_dot``, ``tau`` (relaxation time of Q_in),
        ``open``, ``F_aero`` (generalized aerodynamic force), ``F_contact``, ``stress``,
        ``added_mass`` (2x2), ``p`` (pressure on the grid).  ``frozen`` evaluates the flow for a
        wall held still at this state (V'' = 0 in the pressure), as for a rigid replica.
        """
        dy, res, pbuf = self._eval(y, U0, U0_dot, phase)
        Vdd = np.zeros(2) if frozen else dy[2:4]
        qd = 0.0 if (frozen or self.inlet == "flow") else res[D_QDOT]
        fa = res[R_FA:R_FA + 4].reshape(2, 2)
        if self.inlet == "flow":
            P_sub = res[R_PSUB0] + res[R_PSUBA:R_PSUBA + 2] @ Vdd
        elif frozen and res[R_OPEN]:
            P_sub = res[R_PSUB0]
        else:
            P_sub = res[D_PSUB]
        return {"Vdd": Vdd, "g": res[R_G], "x_min": res[R_XMIN], "x_FS": res[flow.R_XFS],
                "P_sub": P_sub, "Q_min": res[flow.R_QMIN], "Q_FS": res[flow.R_QFS],
                "p_FS": res[R_PFS0] + res[R_PFSA:R_PFSA + 2] @ Vdd + res[R_PFSQ] * qd,
                "Qin_dot": res[D_QDOT], "tau": res[D_TAU], "open": bool(res[flow.R_OPEN]),
                "F_aero": res[R_F0:R_F0 + 2] + fa @ Vdd + res[R_FQ:R_FQ + 2] * qd, "F_contact": res[D_FH],
                "stress": res[D_STRESS], "added_mass": -fa,
                "p": pbuf[0] + Vdd @ pbuf[1:3] + qd * pbuf[3]}

    def steady_rate(self, y, U0: float) -> tuple[np.ndarray, float]:
        """(``rate(y, U0, phase=1)``, ``loads(y, U0, phase=1, frozen=True)["P_sub"]`` [Pa]) from one
        kernel call: the open-glottis rate at a steady drive and the subglottal pressure for a wall
        held still (the same numbers), without the rest of ``loads``."""
        dy, res, _ = self._eval(y, U0, 0.0, 1)
        return dy, float(res[R_PSUB0] if self.inlet == "flow" or res[R_OPEN] else res[D_PSUB])


    def _eval(self, y, U0, U0_dot, phase):
        y = np.asarray(y, dtype=float)
        res = np.zeros(D_SIZE)
        Hbuf = np.empty_like(self.geometry.x)
        pbuf = np.empty((4, Hbuf.shape[0]))
        dy = np.empty(self.n_state)
        c2, c1 = self.static_psub_coef
        evaluate(y, 0.0, U0, U0_dot, self.flow_factor, c2, c1, phase, self.kernel_args(), res, Hbuf, pbuf, dy)
        return dy, res, pbuf
