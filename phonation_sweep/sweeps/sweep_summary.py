"""What the command line says about a sweep: counts by state, stale checkpoints, up-to-date cubes.

Kept apart from the runner (:mod:`phonation_sweep.sweeps.sweep`): these functions only read a cube or
list the checkpoint directory, so the runner's storage can change without touching them.
"""
from __future__ import annotations

import os
from collections import Counter
from pathlib import Path
from typing import Mapping

import numpy as np
import xarray as xr

from .study import Study


#: words of the summary for the status codes of points and runs that are not self-explanatory
POINT_WORDS = {"none": "no instability in range"}
RUN_WORDS = {"none": "not run: no threshold"}


def _counts(counts: Mapping[str, int], words=None) -> str:
    """``5 ok, 1 failed``: the counts of each value, largest first (ties in the order of the values)."""
    words = words or {}
    order = sorted(counts.items(), key=lambda kv: (-kv[1], kv[0]))
    return ", ".join(f"{c} {words.get(v, v) or 'no state'}" for v, c in order)


def _tally(counts: Counter, values) -> None:
    vals, n = np.unique(np.asarray(values).ravel(), return_counts=True)
    for v, c in zip(vals.tolist(), n.tolist()):
        counts[str(v)] += c


#: points decoded at a time by :func:`sweep_summary` (its memory does not grow with the grid)
SUMMARY_BLOCK = 1 << 17


def _blocks(ds: xr.Dataset, var: str, block: int | None = None):
    """``ds`` in slices along the first dimension of ``var``, about ``block`` points each
    (default :data:`SUMMARY_BLOCK`)."""
    block = block or SUMMARY_BLOCK
    dims, shape = ds[var].dims, ds[var].shape
    if not dims:
        yield ds
        return
    rows = max(1, block // max(1, int(np.prod(shape[1:]))))
    for lo in range(0, shape[0], rows):
        yield ds.isel({dims[0]: slice(lo, lo + rows)})


def run_states(ds: xr.Dataset) -> np.ndarray:
    """The state of every nonlinear run of the decoded cube ``ds``: the settled state of an ``ok`` run
    (periodic, subharmonic, rest, unsettled, ramp); ``out_of_validity (periodic)`` ... for a run whose
    validity check failed (never counted with the valid runs); otherwise its ``run_status`` (failed,
    none, skipped)."""
    status = np.asarray(ds["run_status"].values).astype(str)
    if "run_validity" in ds:    # (decode_cube already gives such runs this status)
        bad = np.asarray(ds["run_validity"].values).astype(str) == "out_of_validity"
        status = np.where(bad & (status == "ok"), "out_of_validity", status)
    if "run_state" not in ds:
        return status
    state = np.asarray(ds["run_state"].values).astype(str)
    bad = (status == "out_of_validity") & (state != "")
    status = np.where(bad, np.char.add(np.char.add("out_of_validity (", state), ")"), status)
    return np.where((status == "ok") & (state != ""), state, status)


def sweep_summary(cube: str | os.PathLike, checked: bool = False) -> str:
    """One line: points by status and nonlinear runs by state, e.g.
    ``6 points (5 ok, 1 failed); 2 runs (1 periodic, 1 unsettled)``.

    Reads the cube verified (:func:`sweep.open_cube`) and only its flag variables, decoded a block
    of :data:`SUMMARY_BLOCK` points at a time: its memory does not grow with the grid (the message
    table is not spread onto the points); ``checked``: the cube was just verified whole (an
    up-to-date rerun), so it is not checked twice."""
    from ..io.output import decode_cube
    from .sweep import open_cube

    with open_cube(cube, checked=checked) as raw:
        flags = [v for v in ("status", "run_status", "run_validity", "run_state") if v in raw]
        points: Counter = Counter()
        runs: Counter = Counter()
        if flags:
            for block in _blocks(raw[flags], "status" if "status" in raw else flags[0]):
                ds = decode_cube(block.load())   # (no message table: nothing spread onto the points)
                if "status" in ds:
                    _tally(points, ds["status"].values)
                if "run_status" in ds:
                    _tally(runs, run_states(ds))
        parts = []
        if "status" in raw:
            parts.append(f"{sum(points.values())} points ({_counts(points, POINT_WORDS)})")
        if "run_status" in raw:
            skipped = runs.pop("skipped", 0)
            asked = sum(runs.values())
            parts.append(f"{asked} runs ({_counts(runs, RUN_WORDS)})" if asked else "0 runs")
            if skipped:
                parts.append(f"{skipped} runs outside [nonlinear] where")
        redone = str(raw.attrs.get("redone", "nothing"))
        if redone != "nothing":
            parts.append(f"redone: {redone}")
    return "; ".join(parts)


def cube_is_up_to_date(study: Study, out: str | os.PathLike) -> bool:
    """True if ``out`` is a cube written for exactly this study by exactly this code: the same
    spec hash (axes, base, what to compute) and the same ``source`` (package version and git
    commit, so a changed preset or solver is recomputed).  Rerunning it would compute the same
    points again."""
    from ..io.output import cf_attributes

    path = Path(out)
    if not path.is_file():
        return False
    try:
        with xr.open_dataset(path, engine="netcdf4") as ds:
            same_spec = ds.attrs.get("study_hash") == study.spec_hash and "status" in ds
            source = ds.attrs.get("source")
    except (OSError, ValueError):
        return False
    here = cf_attributes("")["source"]
    return same_spec and source == here and "git unknown" not in here


def stale_checkpoints(study: Study, out: str | os.PathLike) -> list[Path]:
    """Checkpoint stores beside ``out`` that belong to another version of the study (their name
    does not start with this study's spec hash); the runner never reads them."""
    from .sweep import parts_dir

    d = parts_dir(out)
    if not d.is_dir():
        return []
    return sorted(p for p in d.iterdir() if not p.name.startswith((study.spec_hash, ".")))


def disk_bytes(path: Path) -> int:
    """Bytes of a file, or of every file under a directory."""
    if path.is_file():
        return path.stat().st_size
    return sum(f.stat().st_size for f in path.rglob("*") if f.is_file())


def stale_note(study: Study, out: str | os.PathLike) -> str | None:
    """A line telling the user about stale checkpoints (their true size on disk) and the command
    that removes them, or None."""
    import shlex

    stale = stale_checkpoints(study, out)
    if not stale:
        return None
    from .sweep import parts_dir

    size = sum(disk_bytes(p) for p in stale)
    hashes = sorted({p.name.split(".")[0].split("-")[0] for p in stale})
    return (f"note: {parts_dir(out)} holds {len(stale)} checkpoint store(s) ({_size(size)}) of an "
            f"older version of this study (spec {', '.join(hashes)}); they are not used: remove them with "
            f"rm -r {' '.join(shlex.quote(str(p)) for p in stale)}")


def discard_checkpoints(study: Study, out: str | os.PathLike) -> int:
    """Remove this study's own checkpoint stores (``--force``); return how many were removed."""
    import shutil

    from .sweep import parts_dir

    d = parts_dir(out)
    if not d.is_dir():
        return 0
    mine = [p for p in d.iterdir() if p.name.startswith(study.spec_hash)]
    for p in mine:
        if p.is_dir():
            shutil.rmtree(p)
        else:
            p.unlink(missing_ok=True)
    return len(mine)


def _size(n: int) -> str:
    return f"{n / 1e6:.3g} MB" if n >= 1e5 else (f"{n / 1e3:.3g} kB" if n >= 1e3 else f"{n} B")
