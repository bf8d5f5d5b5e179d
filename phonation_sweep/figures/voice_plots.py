"""The figures of a run that voice scientists read first: flow, spectrum, contact signal.

* :func:`flow_figure` — glottal area [mm^2], glottal flow U [ml/s] and its derivative dU/dt
  [l/s^2] over the last few whole cycles, the closed phase shaded and each cycle's MFDR (the
  largest negative dU/dt) marked, as flow-glottograms are read;
* :func:`spectrum_figure` — the level spectrum of the radiated sound at distance r [dB SPL re
  20 µPa per harmonic] over the settled cycles ``measures`` averages over (the transient left
  out), the harmonics k F0 of ``measures``' F0 marked;
* :func:`contact_figure` — an electroglottograph-like contact signal: the width 2 sqrt(r delta)
  of the contact region (delta = max(0, -g), r the fold's radius at the contact point,
  physics/contact.py), which grows with the contact area as an EGG signal does, "contact up",
  with the closed phase shaded and its share of the cycles shown.

Builders return a matplotlib Figure made without pyplot; every title names the preset, the
inlet and its drive (:func:`phonation_sweep.figures.plots.run_title`).  Units are those of
voice science and the same in every panel: time [ms], area [mm^2], flow [ml/s], flow derivative
[l/s^2], contact width and gap [mm], frequency [Hz].
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from ..analysis.dataset import check_variables
from ..analysis.measures import contact_intervals
from ..analysis.sound import P_REF, auto_bandwidth, band_limited_flow, radiated_pressure
from .plots import CONTACT_STYLE, last_cycles, run_title, save_figure

#: default number of whole cycles shown in the time-domain figures
N_CYCLES = 4


def _wrapped(ds: xr.Dataset) -> str:
    import textwrap

    return textwrap.fill(run_title(ds), 90)


def _closed_phase(ax, ds, t0: float, t1: float) -> float:
    """Shade the contact intervals within [t0, t1] [s] on ``ax`` (time in ms); return the
    closed time [s] in that window."""
    t = np.asarray(ds["time"].values, dtype=float)
    iv = np.clip(contact_intervals(ds, t), t0, t1)
    iv = iv[iv[:, 1] > iv[:, 0]] if len(iv) else iv
    if len(iv):
        ax.broken_barh([(a * 1e3, (b - a) * 1e3) for a, b in iv], (0, 1), transform=ax.get_xaxis_transform(),
                       **CONTACT_STYLE)
    return float((iv[:, 1] - iv[:, 0]).sum()) if len(iv) else 0.0


def flow_figure(ds: xr.Dataset, n_cycles: int = N_CYCLES) -> Figure:
    """Glottal area, flow and flow derivative over the last ``n_cycles`` whole cycles."""
    check_variables(ds, ["glottal_area", "flow_rate", "gap"])
    t0, t1, starts = last_cycles(ds, n_cycles)
    t = np.asarray(ds["time"].values, dtype=float)
    bw = auto_bandwidth(ds)
    U = band_limited_flow(ds, bw)
    dU = np.gradient(U, t)
    w = (t >= t0) & (t <= t1)
    fig = Figure(figsize=(8, 6.5), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    panels = ((ds["glottal_area"].values * 1e6, "glottal area A [mm$^2$]", "tab:green"),
              (U * 1e6, "glottal flow U [ml/s]", "tab:blue"),
              (dU * 1e3, "flow derivative dU/dt [l/s$^2$]", "tab:purple"))
    for ax, (y, label, colour) in zip(axes, panels):
        ax.plot(t[w] * 1e3, y[w], color=colour, lw=1.0)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        closed = _closed_phase(ax, ds, t0, t1)
    axes[2].axhline(0, color="0.5", lw=0.6)
    handles = []
    mfdr = [c[np.argmin(dU[c])] for a, b in zip(starts[:-1], starts[1:])     # each cycle's most negative dU/dt
            if len(c := np.flatnonzero((t >= a) & (t < b)))]
    if mfdr:
        handles += axes[2].plot(t[mfdr] * 1e3, dU[mfdr] * 1e3, "v", color="k", ms=6, ls="none", gid="MFDR",
                                label="MFDR (largest -dU/dt) of each cycle")
    if closed > 0:
        handles.append(Patch(**CONTACT_STYLE, label="closed phase (folds in contact)"))
    if handles:
        fig.legend(handles=handles, loc="outside lower center", ncols=2, fontsize="small", frameon=False)
    axes[2].set_xlabel("time [ms]")
    band = "raw flow" if bw is None else f"flow low-passed at {bw / 1e3:g} kHz (as MFDR)"
    axes[0].set_title(f"Glottal flow, last {max(len(starts) - 1, 0)} cycles ({band})\n{_wrapped(ds)}",
                      fontsize="medium")
    return fig


def level_spectrum(p: np.ndarray, fs: float) -> tuple[np.ndarray, np.ndarray]:
    """(frequency [Hz], level [dB re 20 µPa]) of the pressure samples ``p`` [Pa] at rate ``fs``
    [Hz], Hann-windowed and scaled so that a sinusoid's peak reads its RMS level in dB SPL."""
    w = np.hanning(len(p))
    X = np.fft.rfft((p - p.mean()) * w)
    rms = np.sqrt(2.0) * np.abs(X) / w.sum()
    f = np.fft.rfftfreq(len(p), 1.0 / fs)
    return f, 20 * np.log10(np.maximum(rms, 1e-12) / P_REF)


def settled_window(ds: xr.Dataset) -> tuple[float, float, float, int]:
    """(t0, t1, F0, n) of the settled cycles ``measures`` averages over: from the end of the
    transient t0 [s] over its n whole cycles to t1 = t0 + n / F0 [s], and its F0 [Hz]
    (:func:`phonation_sweep.analysis.measures.vibration_measures`); ValueError when the run has no
    settled cycles (unsettled, a ramp, at rest, failed)."""
    from ..analysis.measures import vibration_measures

    m = vibration_measures(ds, praat=False)     # F0, cycles and transient only
    n, F0 = m["n_cycles"], m["F0"]
    if not (m["settled"] and np.isfinite(F0) and np.isfinite(n) and n >= 2):
        raise ValueError(f"the run has fewer than 2 settled cycles (state {m['state']}): no harmonic spectrum")
    t0 = float(ds["time"].values[0]) + float(m["transient_length"])
    return t0, t0 + n / F0, float(F0), int(n)


def spectrum_figure(ds: xr.Dataset, r: float = 0.2, fmax: float = 5000.0) -> Figure:
    """Level spectrum of the radiated sound at ``r`` [m] over the settled cycles ``measures``
    averages over (:func:`settled_window`: the transient left out), harmonics k F0 (``measures``'
    F0) marked up to ``fmax`` [Hz]."""
    t0, t1, F0, n = settled_window(ds)
    p_da = radiated_pressure(ds, r, auto_bandwidth(ds))
    t = np.asarray(p_da["time"].values, dtype=float)
    w = (t >= t0) & (t < t1)
    fs = 1.0 / float(np.median(np.diff(t)))
    f, L = level_spectrum(np.asarray(p_da.values)[w], fs)
    fig = Figure(figsize=(8, 4.5), layout="constrained")
    ax = fig.subplots()
    keep = f <= fmax
    ax.plot(f[keep], L[keep], color="tab:blue", lw=0.8, label="spectrum (Hann window)")
    k = np.arange(1, int(fmax // F0) + 1)
    df = f[1] - f[0]
    peaks = []
    for kk in k:     # the spectrum's maximum within +-F0/4 of k F0
        m = np.flatnonzero(np.abs(f - kk * F0) <= max(F0 / 4, df))
        peaks.append(m[np.argmax(L[m])] if len(m) else None)
    idx = [i for i in peaks if i is not None]
    ax.plot(f[idx], L[idx], "o", mfc="none", color="tab:red", ms=5, gid="harmonics",
            label=f"harmonics k F0, F0 = {F0:.4g} Hz")
    for kk, i in zip(k[:2], peaks[:2]):
        if i is not None:
            ax.annotate(f"H{kk}", (f[i], L[i]), textcoords="offset points", xytext=(4, 4), fontsize="small")
    top = float(L[keep].max())
    ax.set_ylim(top - 80, top + 8)
    ax.set_xlim(0, fmax)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel(f"level at {r:g} m [dB SPL re 20 µPa]")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", fontsize="small")
    ax.set_title(f"Radiated sound at {r:g} m, spectrum of the {n} settled cycles\n{_wrapped(ds)}",
                 fontsize="medium")
    return fig


def contact_signal(ds: xr.Dataset) -> np.ndarray:
    """The EGG-like contact signal [m]: the contact width 2 sqrt(r delta), delta = max(0, -g),
    with r the run's ``contact_radius`` (ValueError without it)."""
    from ..analysis.measure_catalog import no_hertz_contact, run_family

    family = run_family(ds)
    if family:          # (a model family's collision acts on the overlap: no Hertz contact width)
        raise ValueError(f"no contact signal: {no_hertz_contact(family)}")
    r = float(ds.attrs.get("contact_radius", np.nan))
    if not (np.isfinite(r) and r > 0):
        raise ValueError("the run has no contact_radius attribute: no contact signal")
    delta = np.maximum(-np.asarray(ds["gap"].values, dtype=float), 0.0)
    return 2.0 * np.sqrt(r * delta)


def contact_figure(ds: xr.Dataset, n_cycles: int = N_CYCLES) -> Figure:
    """The contact signal (top) and the minimum half-gap g (bottom) over the last ``n_cycles``
    whole cycles, the closed phase shaded and its share of those cycles (the contact quotient
    an electroglottograph would give) in the legend."""
    check_variables(ds, ["gap"])
    t0, t1, starts = last_cycles(ds, n_cycles)
    t = np.asarray(ds["time"].values, dtype=float)
    w = (t >= t0) & (t <= t1)
    c = contact_signal(ds)
    fig = Figure(figsize=(8, 5), layout="constrained")
    ax_c, ax_g = fig.subplots(2, 1, sharex=True, height_ratios=(3, 2))
    ax_c.plot(t[w] * 1e3, c[w] * 1e3, color="tab:red", lw=1.2)
    ax_c.set_ylabel("contact width 2$\\sqrt{r\\delta}$ [mm]\n(EGG-like, contact up)")
    ax_g.plot(t[w] * 1e3, ds["gap"].values[w] * 1e3, color="tab:blue", lw=1.0)
    ax_g.axhline(0, color="0.4", lw=0.7, ls="--")
    ax_g.set_ylabel("minimum half-gap g [mm]")
    ax_g.set_xlabel("time [ms]")
    closed = 0.0
    for ax in (ax_c, ax_g):
        closed = _closed_phase(ax, ds, t0, t1)
        ax.grid(alpha=0.3)
    span = t1 - t0
    label = f"closed phase: {100 * closed / span:.0f} % of the cycles shown" if span > 0 else "closed phase"
    fig.legend(handles=[Patch(**CONTACT_STYLE, label=label)], loc="outside lower center", fontsize="small",
               frameon=False)
    r = float(ds.attrs["contact_radius"])
    ax_c.set_title(f"Contact signal (r = {r * 1e3:.3g} mm, $\\delta$ = max(0, -g))\n{_wrapped(ds)}",
                   fontsize="medium")
    return fig


def voice_figures(ds: xr.Dataset, stem, r: float = 0.2) -> tuple[list[Path], dict[str, str]]:
    """Write ``<stem>_flow.png``, ``<stem>_spectrum.png`` and ``<stem>_contact.png``; return the
    paths written and, for a figure the run cannot give (no two whole cycles for a spectrum, no
    contact radius), its name with the reason."""
    out, skipped = [], {}
    for name, build in (("flow", flow_figure), ("spectrum", lambda d: spectrum_figure(d, r=r)),
                        ("contact", contact_figure)):
        try:
            fig = build(ds)
        except ValueError as exc:
            skipped[name] = str(exc)
            continue
        out.append(save_figure(fig, Path(f"{stem}_{name}.png"), dpi=150))
    return out, skipped
