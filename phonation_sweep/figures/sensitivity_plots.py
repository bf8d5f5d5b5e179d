"""Sensitivity figures: the tornado chart of elasticities at one parameter point, the dominant-
parameter map of a cube with ``dU0_crit_d<name>`` (or a model family's ``dP_sub_crit_d<name>``) variables, and bar charts of a screening's
Morris mu* or Sobol S1 / ST with their confidence intervals."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr

#: relative range of a parameter that is not an axis of the cube, for the dominant parameter
NON_AXIS_RANGE = 0.1


def _save(fig, out) -> Path:
    from ..io.output import atomic_path
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(out, suffix=".partial.png") as tmp:
        fig.savefig(tmp, dpi=120)
    return out


def tornado_figure(sens: dict, title: str = "", top: int = 15):
    """Horizontal bars of the elasticities (theta / U0_crit) dU0_crit/dtheta (a model family's:
    of P_sub_crit), largest |.| on top."""
    from matplotlib.figure import Figure

    what = "U0_crit" if any("elasticity_U0_crit" in e for e in sens.values()) else "P_sub_crit"
    items = sorted(sens.items(), key=lambda kv: -abs(kv[1][f"elasticity_{what}"]))[:top][::-1]
    fig = Figure(figsize=(6.4, 0.32 * len(items) + 1.4), constrained_layout=True)
    ax = fig.add_subplot()
    vals = [e[f"elasticity_{what}"] for _, e in items]
    ax.barh([n for n, _ in items], vals, color=["C3" if v > 0 else "C0" for v in vals], gid="elasticities")
    ax.axvline(0, color="k", lw=0.8)
    ax.set_xlabel(f"elasticity of {what}, (theta / {what}) d{what}/dtheta [-]")
    ax.set_ylabel("parameter theta")
    ax.set_title(title or "local sensitivities of the threshold")
    return fig


def dominant_parameter(ds: xr.Dataset) -> xr.DataArray:
    """Per point, the parameter with the largest |dU0_crit/dtheta| (a family's |dP_sub_crit/dtheta|)
    x Delta theta, Delta theta its axis range if it is an axis of the cube, else NON_AXIS_RANGE x
    its base value; "" where no derivative is finite."""
    from ..sweeps.sensitivity_columns import sensitivity_variables
    from .maps import base_value
    variables = sensitivity_variables(list(ds.data_vars))
    if not variables:
        raise ValueError("the cube has no dU0_crit_d<name> variables: add [threshold] sensitivities = [...]")
    names = list(variables.values())
    contrib = []
    for var, n in variables.items():
        if n in ds.dims:
            span = float(ds[n].max() - ds[n].min())
        else:
            b = base_value(ds, n)
            span = NON_AXIS_RANGE * abs(b) if b is not None else np.nan
        contrib.append(abs(ds[var]) * span)
    stack = xr.concat(contrib, dim="sens_parameter").fillna(-1.0)
    k = stack.argmax("sens_parameter").values
    best = stack.max("sens_parameter").values
    labels = np.where(best >= 0, np.asarray(names, dtype=object)[k], "")
    da = xr.DataArray(labels.astype(object), dims=stack.dims[1:], coords={d: ds[d] for d in stack.dims[1:]},
                      name="dominant_parameter")
    what = next(iter(variables))[1:].split("_d")[0] if variables else "U0_crit"
    da.attrs["long_name"] = f"parameter of largest |d{what}/dtheta| x its study range"
    return da


def write_dominant_map(cube, x: str, y: str, sel=None, out=None) -> Path:
    """The categorical map of ``dominant_parameter`` (``plot map CUBE --var dominant_parameter``)."""
    from ..sweeps.verify import open_verified   # checked against its checksums, netCDF or .zarr
    from .maps import map_figure, parse_sel, sel_suffix

    with open_verified(cube, "cube file") as ds:
        ds = ds.load()
    ds["dominant_parameter"] = dominant_parameter(ds)
    sel_si = parse_sel(sel, ds) if isinstance(sel, list) or sel is None else dict(sel)
    fig, _ = map_figure(ds, x, y, "dominant_parameter", sel_si)
    cube = Path(cube)
    return _save(fig, out or cube.with_name(f"{cube.stem}_dominant_parameter_{x}_{y}{sel_suffix(ds, sel_si)}.png"))


def screening_figure(ds: xr.Dataset):
    """Bars of Morris mu* (or Sobol S1 and ST) per parameter, one panel per output, with the
    bootstrap confidence intervals as error bars."""
    from matplotlib.figure import Figure

    morris = ds.attrs.get("method") == "morris"
    outs = [str(o) for o in ds.output.values]
    fig = Figure(figsize=(6.4, 2.6 * len(outs) + 0.6), constrained_layout=True)
    axes = fig.subplots(len(outs), 1, squeeze=False)[:, 0]
    pars = [str(p) for p in ds.parameter.values]
    xs = np.arange(len(pars))
    for ax, o in zip(axes, outs):
        unit = str(ds.output_units.sel(output=o).values)
        if morris:
            ax.bar(xs, ds.mu_star.sel(output=o), yerr=ds.mu_star_conf.sel(output=o), capsize=3, color="C0",
                   label="mu*", gid="mu_star")
            ax.plot(xs, ds.sigma.sel(output=o), "kD", ms=4, label="sigma")
            ax.set_ylabel(f"{o}: mu*, sigma [{unit}]")
        else:
            w = 0.38
            ax.bar(xs - w / 2, ds.S1.sel(output=o), w, yerr=ds.S1_conf.sel(output=o), capsize=3, label="S1", gid="S1")
            ax.bar(xs + w / 2, ds.ST.sel(output=o), w, yerr=ds.ST_conf.sel(output=o), capsize=3, label="ST", gid="ST")
            ax.set_ylabel(f"{o}: Sobol index [-]")
        ax.set_xticks(xs, pars, rotation=30, ha="right")
        ax.legend(fontsize=8)
        note = empty_panel_note(ds, o, "mu_star" if morris else "ST")
        if note:
            ax.text(0.5, 0.5, note, transform=ax.transAxes, ha="center", va="center", fontsize=8, wrap=True,
                    bbox={"facecolor": "white", "edgecolor": "0.6"}, gid="no_indices")
    axes[-1].set_xlabel("parameter")
    conf = ds.attrs.get("conf_level", 0.95)
    axes[0].set_title(f"{ds.attrs.get('method')} screening, {ds.attrs.get('n_evaluations')} evaluations "
                      f"(error bars: {float(conf):.0%} bootstrap intervals)", fontsize=9)
    return fig


def empty_panel_note(ds: xr.Dataset, output: str, key: str) -> str:
    """The text of a panel without any finite index (no usable trajectory or block): why, from the
    indices file's ``excluded_note``; "" where the panel has bars."""
    if np.isfinite(np.asarray(ds[key].sel(output=output).values, dtype=float)).any():
        return ""
    used = int(ds.n_groups_used.sel(output=output)) if "n_groups_used" in ds else 0
    why = next((n.split(": ", 1)[1] for n in str(ds.attrs.get("excluded_note", "")).split("; ")
                if n.startswith(f"{output}: ")), "")
    group = "trajectories" if ds.attrs.get("method") == "morris" else "Saltelli blocks"
    return f"no indices of {output}: " + (why.replace(" (", "\n(", 1) if why else
                                          f"{used} of {ds.attrs.get('n_groups', '?')} {group} usable")


def write_screening(path, out=None) -> Path:
    """The screening bar chart of an indices file, as PNG beside it by default."""
    from ..io.output import open_netcdf
    with open_netcdf(path, "sensitivity file") as ds:
        fig = screening_figure(ds.load())
    return _save(fig, out or Path(path).with_suffix(".png"))


def write_tornado(sens: dict, out, title: str = "") -> Path:
    """The tornado chart as PNG."""
    return _save(tornado_figure(sens, title), out)

