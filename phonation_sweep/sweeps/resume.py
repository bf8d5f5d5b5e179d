"""The one rerun rule of ``phonation-sweep sweep``, for ``.nc`` and ``.zarr`` outputs alike.

:func:`prepare_output` looks at what is at ``--out`` before a run (under the writer lock) and
decides, saying in one line what it does:

* nothing there, or an unfinished store of this study: run (resuming from every saved chunk);
* a finished cube of this study, written by this code, whose checksums all match: **up to date**,
  nothing is computed;
* the same, with damaged chunks: each is named, and exactly those chunks are computed again (a
  ``.zarr`` result forgets them; the intact chunks of a netCDF cube are taken into a checkpoint);
* a cube of another version of the study, of an older cube format (no checksums) or unreadable:
  it is **kept as a backup** beside the output (``<name>.<old spec hash>.nc``), named in a note, and
  a new cube is written;
* a cube of this study written by other code (another git commit): recomputed, and the note says
  which cube is replaced;
* ``force``: this study's checkpoint (and a ``.zarr`` result) is discarded and everything is
  recomputed.
"""
from __future__ import annotations

import json
import os
import shutil
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from .checksums import CUBE_FORMAT


@dataclass(frozen=True)
class Prepared:
    """What the run has to do: nothing (``up_to_date``) or compute, with ``redo`` naming the
    chunks computed again and why."""
    up_to_date: bool = False
    redo: dict[int, str] = field(default_factory=dict)


@dataclass(frozen=True)
class Identity:
    """What a file or store at the output is."""
    readable: bool
    finished: bool = False
    spec_hash: str | None = None
    source: str = ""
    cube_format: int = 1
    n_points: int | None = None
    reason: str = ""


def identify(out: str | os.PathLike) -> Identity:
    """Read the identity of the cube or store at ``out`` (which exists; an interrupted swap of a
    ``.zarr`` result's shards already recovered, see :func:`prepare_output`)."""
    from .sweep import is_zarr_result

    out = Path(out)
    try:
        if is_zarr_result(out):
            import zarr

            if not (out / "zarr.json").exists():
                return Identity(False, reason="a directory that is not a zarr store")
            g = zarr.open_group(str(out), mode="r")
            a = dict(g.attrs)
            return Identity(True, "message" in g and "status" in g, a.get("spec_hash"), str(a.get("source", "")),
                            int(a.get("cube_format", 1)), a.get("n_points"))
        import xarray as xr

        with xr.open_dataset(out, engine="netcdf4") as ds:
            a = ds.attrs
            n = int(ds["status"].size) if "status" in ds else None
            return Identity(True, "status" in ds, a.get("study_hash"), str(a.get("source", "")),
                            int(a.get("cube_format", 1)), n)
    except Exception as exc:
        return Identity(False, reason=f"{type(exc).__name__}")


def backup_path(out: Path, tag: str) -> Path:
    """``results/default.<tag>.nc`` (``.<tag>.1.nc`` ... if taken)."""
    suffix = out.suffix
    base = out.with_name(f"{out.stem}.{tag}")
    cand = Path(f"{base}{suffix}")
    i = 1
    while cand.exists():
        cand = Path(f"{base}.{i}{suffix}")
        i += 1
    return cand


def prepare_output(study, out: str | os.PathLike, *, force: bool = False,
                   note: Callable[[str], None] | None = None) -> Prepared:
    """Decide what a run on ``out`` has to do (see the module docstring); hold the writer lock."""
    from ..io.output import cf_attributes
    from .sweep import is_zarr_result
    from .sweep_summary import discard_checkpoints

    from .shards import recover

    note = note or (lambda msg: print(msg, file=sys.stderr, flush=True))
    out = Path(out)
    zarr = is_zarr_result(out)
    if zarr:
        recover(out)
    if force:
        discard_checkpoints(study, out)
        if zarr and out.exists():
            ident = identify(out)
            if not ident.readable:
                raise _not_ours(out, ident)
            shutil.rmtree(out)
        return Prepared()
    if not out.exists():
        return Prepared()
    if zarr and out.is_dir() and not any(out.iterdir()):
        out.rmdir()
        return Prepared()
    ident = identify(out)
    if not ident.readable:
        if zarr and not (out / "zarr.json").exists() and not (out / "chunk_record").exists():
            raise _not_ours(out, ident)
        bak = _backup(out, "unreadable")
        note(f"note: {out} is not a readable cube ({ident.reason}): kept as {bak}; a new cube replaces it")
        return Prepared()
    if ident.spec_hash != study.spec_hash:
        bak = _backup(out, str(ident.spec_hash or "old")[:12])
        what = "cube" if ident.finished else "unfinished store"
        note(f"note: {out} is the {what} of another version of this study (spec {ident.spec_hash}, "
             f"{ident.n_points} points; now spec {study.spec_hash}, {study.n_points} points): kept as {bak}; "
             f"the new cube replaces it")
        return Prepared()
    if not ident.finished:
        return Prepared()       # this study's store: resume
    if ident.cube_format < CUBE_FORMAT:
        bak = _backup(out, f"format{ident.cube_format}")
        note(f"note: {out} is in cube format {ident.cube_format} (no checksums; now format {CUBE_FORMAT}): "
             f"kept as {bak}; the new cube replaces it")
        return Prepared()
    here = cf_attributes("")["source"]
    if ident.source != here or "git unknown" in here:
        note(f"note: {out} was written by other code ({ident.source}; now {here}): it is recomputed and replaced")
        if zarr:
            shutil.rmtree(out)
        return Prepared()
    return _repair_plan(study, out, note)


def _not_ours(out: Path, ident: Identity):
    from .store import StoreError

    return StoreError(f"{out} exists and is not a sweep result ({ident.reason}): choose another --out")


def _backup(out: Path, tag: str) -> Path:
    bak = backup_path(out, tag)
    os.rename(out, bak)
    return bak


def _repair_plan(study, out: Path, note) -> Prepared:
    """Up to date if every checksum matches; else the damaged chunks to compute again."""
    from .sweep import is_zarr_result
    from .verify import verify_cube

    damage = verify_cube(out)
    if not damage:
        return Prepared(up_to_date=True)
    for d in damage[:5]:
        note(f"warning: {out}: {d.text()}")
    if len(damage) > 5:
        note(f"warning: {out}: ... and {len(damage) - 5} more damaged pieces")
    chunks = sorted({d.chunk for d in damage if d.chunk >= 0})
    tables = {d.var for d in damage if d.chunk < 0}
    if is_zarr_result(out):
        _forget_chunks(study, out, chunks)   # the tables are written again when the store is finished
    elif tables & {"message", "message_point", "message_run", "message_id", "chunk_record"}:
        note(f"repairing {out}: its message table is damaged, so every chunk is computed again")
        return Prepared(redo={k: "damaged in the cube" for k in range(study.n_chunks)})
    else:
        _import_intact(study, out, set(chunks))
    note(f"repairing {out}: computing {len(chunks)} damaged chunk{'s' * (len(chunks) != 1)} of "
         f"{study.n_chunks} again" + ("" if chunks else " (and rewriting its tables)"))
    return Prepared(redo={k: "damaged in the cube" for k in chunks})


def _forget_chunks(study, out: Path, chunks: list[int]) -> None:
    from .store import CheckpointStore

    store = CheckpointStore(out, study, create=False)
    for k in chunks:
        store._clear(k)


def _import_intact(study, out: Path, damaged: set[int]) -> None:
    """Copy every intact chunk of the netCDF cube ``out`` into this study's checkpoint store
    (values as stored, messages, engine), so that the run computes only the damaged ones."""
    import xarray as xr

    from .cube import Layout
    from .store import CheckpointStore, ChunkResult
    from .sweep import checkpoint_path

    store = CheckpointStore(checkpoint_path(study, out), study)
    missing = set(store.verify(warn=lambda msg: None)) - damaged
    if not missing:
        return
    lay = Layout(study)
    n, c = study.n_points, study.chunk_size
    with xr.open_dataset(out, engine="netcdf4", decode_cf=False, mask_and_scale=False) as raw:
        flat = {}
        for v in lay.all_vars:
            a = np.asarray(raw[v].values)
            flat[v] = a.reshape((n,) + ((lay.n_runs,) if v in lay.run_vars else ()))
        records = [json.loads(str(t)) for t in np.asarray(raw["chunk_record"].values).tolist()]
        texts = [str(t) for t in np.asarray(raw["message"].values).tolist()]
        point, run, mid = (np.asarray(raw[v].values) for v in ("message_point", "message_run", "message_id"))
    by_chunk: dict[int, list[tuple[int, int, str]]] = {}
    for p, j, m in zip(point.tolist(), run.tolist(), mid.tolist()):
        by_chunk.setdefault(p // c, []).append((p - (p // c) * c, j, texts[m]))
    for k in sorted(missing):
        r = study.chunk_indices(k)
        res = ChunkResult(k, study.spec_hash, np.arange(r.start, r.stop, dtype=np.int64),
                          {v: flat[v][r.start:r.stop] for v in lay.all_vars}, by_chunk.get(k, []))
        store.write(res, records[k].get("engine", "unknown"), records[k].get("redone", ""))
