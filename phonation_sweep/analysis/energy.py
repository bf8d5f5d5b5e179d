"""Energy budgets of a run, evaluated from its recorded states (independently of the integrator).

``fold_energy_balance``: the fold's kinetic + spring + Hertz energy against the aerodynamic work
minus the damping loss that the solver integrates (``work_aero``, ``work_damping``).
``channel_energy_budget``: for the pressure inlet, the power from the lung through the trachea
into the channel and out at the separation point, each term from the kernel's pressure p(x) at
the recorded states (used by ``tests/test_airways.py`` and ``scripts/airways_tables.py``).
All energies per unit depth of the half channel are in J/m, powers in W/m; the fold's in J.
"""
from __future__ import annotations

import numpy as np


def fold_energy_balance(model, ds) -> tuple[float, float]:
    """(max over the run of |E - E0 - (W_aero - W_damping)| [J], the dissipated W_damping [J])
    with E = 1/2 V'^T M V' + 1/2 V^T K V + 2/5 kH delta^5/2 (delta the penetration; kH the Hertz
    constant the model's kernel uses, ``model.ct[0]``: the given one or that of the material)."""
    st = model.structure
    V = np.stack([ds.V1.values, ds.V2.values])
    Vd = np.stack([ds.V1_dot.values, ds.V2_dot.values])
    delta = np.maximum(-ds.gap.values, 0.0)
    E = (0.5 * np.einsum("in,ij,jn->n", Vd, st.M, Vd) + 0.5 * np.einsum("in,ij,jn->n", V, st.K, V)
         + 0.4 * model.ct[0] * delta ** 2.5)
    balance = (E - E[0]) - (ds.work_aero.values - ds.work_damping.values)
    return float(np.max(np.abs(balance))), float(ds.work_damping.values[-1])


def channel_energy_budget(model, ds, P_lung: float) -> dict[str, float]:
    """Integrated energy budget of a pressure-inlet run without closure (trapezoid in time).

    Keys: ``into`` (the power entering the channel, (P_sub + 1/2 rho u_in^2) Q_in), ``channel``
    (the change of the air's kinetic energy in [-L0, x_FS] plus the flux out at the moving
    separation point, the work on the walls and the Poiseuille dissipation), ``wall_abs`` (the
    integral of |wall power|), ``lung`` (P_lung U_in) and ``lung_side`` (R_sub U_in^2 + P_sub U_in
    + the change of 1/2 L_sub U_in^2; U_in = 2 h Q_in the volume flow, W per whole glottis).
    """
    from ..physics import flow
    from ..physics.geometry import surface

    p = model.params
    geo, rho, nu, kp = model.geometry, p.fluid.rho, p.fluid.nu, p.fluid.poiseuille_coefficient
    h2 = 2 * p.geometry.h
    slip = float(model.fl[flow.FL_SLIP])   # 3 lambda: the loss is k_P nu u / (H (H + slip))
    x, t = geo.x, ds.time.values
    rows = []
    for i in range(len(t)):
        V = np.array([ds.V1.values[i], ds.V2.values[i]])
        Vd = np.array([ds.V1_dot.values[i], ds.V2_dot.values[i]])
        Qin = ds.Q_in.values[i] / h2
        ld = model.loads(np.r_[V, Vd, Qin], P_lung, phase=1)
        xfs = ld["x_FS"]
        k = np.searchsorted(x, xfs, side="right")
        xs = np.r_[x[:k], xfs]
        H = geo.height(V)
        u = (Qin + Vd @ geo.Phi) / H
        Hf = geo.H0 - surface(xfs, V[0], V[1], geo.coef)[0]
        uf = ld["Q_FS"] / Hf
        dHf = -(Vd @ np.array([np.interp(xfs, x, geo.phi[0]), np.interp(xfs, x, geo.phi[1])]))
        rows.append((np.trapezoid(np.r_[(0.5 * rho * u**2 * H)[:k], 0.5 * rho * uf**2 * Hf], xs),
                     np.trapezoid(np.r_[(kp * rho * nu * u**2 / (H + slip))[:k], kp * rho * nu * uf**2 / (Hf + slip)], xs),
                     np.trapezoid(np.r_[(ld["p"] * -(Vd @ geo.phi))[:k], ld["p_FS"] * dHf], xs),
                     (ld["P_sub"] + 0.5 * rho * u[0] ** 2) * Qin,
                     (ld["p_FS"] + 0.5 * rho * uf**2) * ld["Q_FS"], 0.5 * rho * uf**2 * Hf))
    KE, D, wall, into, out, e_fs = np.array(rows).T
    moving_boundary = -e_fs * np.gradient(ds.x_FS.values, t)   # the separation point moves
    channel = (KE[-1] - KE[0]) + np.trapezoid(out + moving_boundary + wall + D, t)
    U, Ps = ds.Q_in.values, ds.P_sub.values
    ap = p.airways
    return {"into": float(np.trapezoid(into, t)), "channel": float(channel),
            "wall_abs": float(np.trapezoid(np.abs(wall), t)), "lung": float(np.trapezoid(P_lung * U, t)),
            "lung_side": float(np.trapezoid(ap.R_sub * U**2 + Ps * U, t) + 0.5 * ap.L_sub * (U[-1]**2 - U[0]**2))}
