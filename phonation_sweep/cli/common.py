"""Helpers shared by the command groups: --preset/--set, UsageError, strict JSON output."""
from __future__ import annotations

import argparse
import json
import os
import numpy as np

from ..physics.families import is_family
from ..physics.params import ModelParams, check_inlet_applies


#: commands that need the seed's model (its geometry, continuation or calibration), not a family's
SEED_ONLY_COMMANDS = ("locus", "bifurcation", "calibrate")


class UsageError(ValueError):
    """Bad command-line input; printed as one line, exit code 2."""


def check_out_path(path: str, option: str = "--out", directory_ok: bool = False) -> None:
    """UsageError unless ``path`` can be written: not a directory (unless ``directory_ok``: a
    ``.zarr`` store is one), and its nearest existing ancestor is a directory (missing directories
    are created by the writers)."""
    from pathlib import Path

    p = Path(path)
    if p.is_dir() and directory_ok:
        p = p / "zarr.json"
    elif p.is_dir():
        raise UsageError(f"{option} {path!r} is a directory: give a file name inside it")
    for parent in p.absolute().parents:
        if parent.exists():
            if not parent.is_dir():
                raise UsageError(f"{option} {path!r} cannot be written: {str(parent)!r} is a file, not a directory")
            if not os.access(parent, os.W_OK):
                raise UsageError(f"{option} {path!r} cannot be written: no permission in {str(parent)!r}")
            return


def parse_sets(items: list[str] | None) -> dict[str, str | float]:
    """``["eta=1.5", "gap=0.25mm"]`` -> ``{"eta": "1.5", "gap": 2.5e-4}``: a value with a unit is
    converted to SI with the units a study file takes (:func:`set_value`), others stay text."""
    out = {}
    for item in items or []:
        if "=" not in item:
            raise UsageError(f"--set {item!r} is malformed: expected NAME=VALUE")
        k, v = item.split("=", 1)
        out[k.strip()] = set_value(k.strip(), v.strip())
    return out


def set_value(name: str, text: str) -> str | float:
    """``--set NAME=TEXT``'s value: ``0.25mm`` -> 2.5e-4 (SI, as ``{value = 0.25, unit = "mm"}`` in a
    study file, sweeps/units.py); a bare number or a word (``inlet=pressure``) is returned as text
    for the parameter's own conversion.  UsageError for a unit that does not fit the parameter."""
    import re

    from ..sweeps.units import PARAM_UNITS, StudyError, quantity_from_text

    try:
        float(text)
        return text      # a bare number: the parameter converts (and range-checks) the text itself
    except ValueError:
        pass
    if not re.match(r"[-+]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)", text):
        return text      # a word (inlet=pressure, shape=...)
    try:
        return quantity_from_text(text, PARAM_UNITS.get(name), f"--set {name}")
    except StudyError as exc:
        raise UsageError(str(exc)) from None


def resolve_params(args) -> ModelParams:
    """The preset named by ``--preset`` with the ``--set`` overrides applied (validated); a
    ParameterError if a --set parameter has no effect with the chosen inlet."""
    from ..physics.presets import get_preset

    sets = parse_sets(args.set)
    base = get_preset(args.preset)
    if is_family(base):    # a model family: its own names
        command = getattr(getattr(args, "func", None), "__name__", "")[5:]
        if command in SEED_ONLY_COMMANDS:
            raise UsageError(f"{command} is available for the seed's model only: preset {args.preset} is of the "
                             f"family {base.family} (threshold, simulate, params, sweep work with it)")
        return base.with_overrides(sets)
    params = apply_overrides(base, sets)
    check_inlet_applies(params, sets)   # a --set that the chosen inlet would silently ignore
    return params


def apply_overrides(base: ModelParams, sets: dict[str, str]) -> ModelParams:
    """``base`` with ``--set`` values applied.  The derived study axis ``frequency_scale`` is a
    factor on the base's f1 and f2 (as in a study), and cannot be combined with --set f1/f2."""
    sets = dict(sets)
    if "frequency_scale" in sets:
        text = sets.pop("frequency_scale")
        try:
            s = float(text)
        except ValueError:
            raise UsageError(f"--set frequency_scale={text!r} is not a number") from None
        if not (np.isfinite(s) and 0.1 <= s <= 10):
            raise UsageError(f"frequency_scale = {s!r} is out of range: must be in [0.1, 10]")
        if {"f1", "f2"} & set(sets):
            raise UsageError("--set frequency_scale cannot be combined with --set f1 or f2")
        sets["f1"] = base.structure.f1 * s
        sets["f2"] = base.structure.f2 * s
    return base.with_overrides(sets)


def add_model_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--preset", default="sidlof2005", help="parameter preset (phonation-sweep presets lists them)")
    p.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="override a parameter, in SI or with a unit as in a study file, e.g. --set eta=1.5 "
                        "--set gap=0.25mm --set V_sub=5cm^3 (also the study axis frequency_scale, a factor "
                        "on f1 and f2; default: the preset as it is)")


def _jsonable(v):
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, (np.floating, np.integer)):
        return v.item()
    if isinstance(v, dict):
        return {k: _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    return v


def _nan_to_none(v):
    if isinstance(v, float) and not np.isfinite(v):
        return None
    if isinstance(v, dict):
        return {k: _nan_to_none(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_nan_to_none(x) for x in v]
    return v


def print_json(obj) -> None:
    """Strict JSON: NaN and infinities are written as null."""
    print(json.dumps(_nan_to_none(_jsonable(obj)), indent=2, allow_nan=False))


def compile_note(*kernels) -> str | None:
    """``compiling the solver ...`` when one of the compiled functions ``kernels`` (the entry
    kernels a command calls, e.g. ``adaptive.integrate_adaptive``) is neither compiled in this
    process nor in numba's on-disk cache yet, so the first run's silence is explained.  The
    right-hand side ``evaluate`` is always asked too: it is called by address, not linked into
    the entry kernels' cached code, so it compiles on its own after a change to the model."""
    from ..physics.kernel import is_cached, is_compiled
    from ..physics.model import evaluate

    if not is_compiled() or all(is_cached(k) for k in (*kernels, evaluate)):
        return None
    return ("compiling the solver (first run only: numba compiles the kernels once and caches them; "
            "minutes on 2 cores, with no progress meanwhile; docs/sweeps.md lists measured times)...")


def check_sensitivity_names(params, names, option: str) -> None:
    """UsageError in one line where ``option``'s names give no sensitivities at all: an empty
    list, or only parameters that do not act with this model (its inlet, its family)."""
    if names is None or names == "all":
        return
    if is_family(params):
        from ..solvers.family_sensitivity import family_names as resolve
    else:
        from ..solvers.sensitivity_common import resolve_names as resolve
    given = [n.strip() for n in str(names).split(",") if n.strip()]
    if not given:
        raise UsageError(f"{option}={names!r} gives no parameter names: give NAME,... "
                         f"or all")
    if not resolve(params, given):
        where = (f"the {params.airways.inlet} inlet" if not is_family(params)
                 else f"the {params.family} family")
        raise UsageError(f"{option} {names}: none of these parameters acts with {where}, so there is "
                         f"nothing to differentiate")
