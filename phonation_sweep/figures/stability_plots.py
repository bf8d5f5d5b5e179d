"""Figures of the linear stability analysis: root locus against U0 and U0_crit against eta.

Titles state the parameters held fixed.  In a divergence case the root locus is sampled ever
closer to U0,crit, where a real eigenvalue (0 Hz) reaches zero as the static equilibrium is
lost, and that crossing is marked as such; U0_crit(eta) draws no line through a change of kind
and no onset frequency where there is none (divergence).
"""
from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from ..physics.model import Model
from .plots import save_figure
from ..solvers.threshold import find_threshold, linearise


def fixed_parameters(params, omit=()) -> str:
    """``sidlof2005: eta = 2, gap = 0.25 mm, f1 = 135.7 Hz, f2 = 244.3 Hz, ...`` for titles."""
    items = [("eta", params.fluid.eta, 1, ""), ("gap", params.geometry.gap, 1e3, " mm"),
             ("f1", params.structure.f1, 1, " Hz"), ("f2", params.structure.f2, 1, " Hz"),
             ("shape_scale", params.geometry.shape_scale, 1, "")]
    text = ", ".join(f"{n} = {v * f:.4g}{u}" for n, v, f, u in items if n not in omit)
    return f"{params.name}: {text}" if getattr(params, "name", "") else text


def _eigenvalues(model: Model, U0_values) -> np.ndarray:
    """Rows (U0, Re lambda [1/s], Im lambda / 2 pi [Hz]) of the upper-half-plane eigenvalues."""
    pts = []
    for U in U0_values:
        try:
            lam = linearise(model, float(U)).eigenvalues
        except ValueError:      # no static equilibrium (beyond divergence)
            continue
        lam = lam[lam.imag >= 0]
        pts.extend((U, l.real, l.imag / (2 * np.pi)) for l in lam)
    return np.array(pts).reshape(-1, 3)


def root_locus_figure(model: Model, path, U0_values=None):
    """Write :func:`root_locus_fig` as PNG (atomically); return the path."""
    return save_figure(root_locus_fig(model, U0_values), path, dpi=110)


def root_locus_fig(model: Model, U0_values=None) -> Figure:
    """Eigenvalues (growth rate [1/s] against frequency [Hz]) coloured by U0, crossing marked."""
    thr = find_threshold(model, criticality="none")
    found = np.isfinite(thr.U0_crit)
    top = (thr.U0_crit * (1.0 if thr.kind == "divergence" else 1.3)) if found else 5.0
    if U0_values is None:
        U0_values = np.linspace(0.1, top, 60)
        if found and thr.kind == "divergence":    # approach the fold, where a real eigenvalue -> 0
            U0_values = np.concatenate([U0_values, thr.U0_crit * (1 - np.logspace(-1, -6, 16))])
    pts = _eigenvalues(model, np.sort(np.asarray(U0_values, dtype=float)))
    fig = Figure(figsize=(11, 4.8), layout="constrained")
    ax, ax2 = fig.subplots(1, 2)
    sc = ax.scatter(pts[:, 2], pts[:, 1], c=pts[:, 0], s=10, cmap="viridis")
    fig.colorbar(sc, ax=ax, label="reference flow velocity U0 [m/s]")
    ax.axhline(0, color="k", lw=0.8)
    sc2 = ax2.scatter(pts[:, 0], pts[:, 1], c=pts[:, 2], s=10, cmap="plasma")
    fig.colorbar(sc2, ax=ax2, label="frequency Im(λ)/2π [Hz]")
    ax2.axhline(0, color="k", lw=0.8)
    if found and thr.kind == "flutter":
        ax.plot([thr.f_crit], [0], "r*", ms=14, label=f"flutter onset: complex pair crosses at {thr.f_crit:.1f} Hz",
                gid="crossing")
        ax2.axvline(thr.U0_crit, color="r", ls="--", label=f"U0,crit = {thr.U0_crit:.4f} m/s (flutter)")
    elif found:
        label = f"divergence: a real eigenvalue (0 Hz) reaches 0 at U0,crit = {thr.U0_crit:.4f} m/s"
        ax.plot([0.0], [0.0], "rD", ms=9, mfc="none", mew=2, label=label, gid="crossing")
        ax2.plot([thr.U0_crit], [0.0], "rD", ms=9, mfc="none", mew=2, gid="crossing_U0")
        ax2.axvline(thr.U0_crit, color="r", ls="--", label=f"U0,crit (divergence: {thr.message})")
    if found:
        h1, l1 = ax.get_legend_handles_labels()
        h2, l2 = ax2.get_legend_handles_labels()
        fig.legend(h1 + h2, l1 + l2, loc="outside lower center", ncols=1, fontsize="small", frameon=False)
    ax.set_xlabel("frequency Im(λ)/2π [Hz]")
    ax.set_ylabel("growth rate Re(λ) [1/s]")
    ax.set_title("root locus")
    ax2.set_xlabel("reference flow velocity U0 [m/s]")
    ax2.set_ylabel("growth rate Re(λ) [1/s]")
    ax2.set_title("eigenvalue real parts against U0")
    fig.suptitle(f"Linearised model, {fixed_parameters(model.params)}", fontsize="medium")
    return fig


def _runs(mask: np.ndarray):
    """(start, stop) of the contiguous True stretches of ``mask``."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(int), [0]])))
    return list(zip(edges[::2], edges[1::2]))


def threshold_vs_eta_figure(params, path, etas=None):
    """Write :func:`threshold_vs_eta_fig` as PNG (atomically); return the path."""
    return save_figure(threshold_vs_eta_fig(params, etas), path, dpi=110)


def threshold_vs_eta_fig(params, etas=None) -> Figure:
    """U0_crit [m/s] (and onset frequency [Hz]) against the separation constant eta.

    Each kind of instability is its own line (no line through a change of kind); the onset
    frequency exists only for flutter."""
    etas = np.linspace(1.1, 5.0, 25) if etas is None else np.asarray(etas, dtype=float)
    res = [find_threshold(params.with_overrides({"eta": float(e)}), criticality="none") for e in etas]
    U = np.array([r.U0_crit for r in res])
    f = np.array([r.f_crit if r.kind == "flutter" else np.nan for r in res])
    kinds = np.array([r.kind for r in res])
    fig = Figure(figsize=(7, 4.8), layout="constrained")
    ax = fig.subplots()
    ax2 = ax.twinx()
    style = {"flutter": ("o-", "C0"), "divergence": ("s-", "k")}
    for kind, (fmt, colour) in style.items():
        for i, (a, b) in enumerate(_runs(kinds == kind)):
            ax.plot(etas[a:b], U[a:b], fmt, color=colour, gid=f"U0_crit_{kind}",
                    label=f"U0,crit ({kind})" if i == 0 else None)
    for i, (a, b) in enumerate(_runs(kinds == "flutter")):
        ax2.plot(etas[a:b], f[a:b], "--", color="r", gid="f_crit", label="f_crit (flutter)" if i == 0 else None)
    none = kinds == "none"
    if none.any():
        ax.plot(etas[none], np.zeros(none.sum()), "x", color="0.4", label="no threshold in U0_range")
    ax.set_xlabel("flow separation constant η [-]")
    ax.set_ylabel("critical reference flow velocity U0,crit [m/s]")
    ax2.set_ylabel("onset frequency f_crit [Hz]", color="r")
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    fig.legend(h1 + h2, l1 + l2, loc="outside lower center", ncols=3, fontsize="small", frameon=False)
    ax.set_title(f"Phonation threshold against η\n({fixed_parameters(params, omit=('eta',))})", fontsize="medium")
    return fig
