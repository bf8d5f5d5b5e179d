"""Verified reads of a finished cube, netCDF or ``.zarr``: every chunk of every variable, the
message table and the coordinates against the checksums stored with the result.

* A netCDF cube (format 2) holds ``chunk_record(chunk)``: one JSON text per sweep chunk with its
  point range, engine and the checksum of each variable over its points
  (:mod:`phonation_sweep.sweeps.checksums`), and the global attribute ``table_checksums``.  Opening
  it (:func:`open_verified`) checks all of it first: a netCDF cube is small enough to be read
  once (it was held in memory to be written).
* A ``.zarr`` result keeps the checkpoint's ``chunk_record`` (the same checksums per chunk) and
  ``table_checksums`` in its attributes.  :func:`open_zarr_result` opens it lazily: each chunk is
  checked when it is read, so a mean over one row reads and checks only that row's chunks.
* Damage stops the reader with :class:`CubeDamaged`, one line naming the variable and the chunk
  and the command that repairs it; :func:`verify_cube` lists all damage (``phonation-sweep verify``).
"""
from __future__ import annotations

import json
import os
import re
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import xarray as xr

from ..io.output import FileFormatError
from .checksums import CUBE_FORMAT, array_checksum
from .store import is_zarr_result

_WARNED: set[str] = set()


class CubeDamaged(RuntimeError):
    """A cube whose values do not match their checksums (one line, exit code 1)."""

    user_facing = True
    exit_code = 1


class CubeUnverifiable(CubeDamaged):
    """A cube without checksums (written before cube format 2)."""


@dataclass(frozen=True)
class Damage:
    """One damaged piece: variable ``var`` in chunk ``chunk`` (points ``start`` .. ``stop - 1``),
    or a whole table (``chunk = -1``)."""
    var: str
    chunk: int
    start: int
    stop: int
    reason: str

    def text(self) -> str:
        if self.chunk < 0:
            return f"{self.var}: {self.reason}"
        pts = f"point {self.start}" if self.stop - self.start == 1 else f"points {self.start}-{self.stop - 1}"
        return f"variable {self.var}, chunk {self.chunk} ({pts}): {self.reason}"


def repair_hint(path: str | os.PathLike, history: str = "") -> str:
    """``rerun 'phonation-sweep sweep STUDY --out PATH' to repair it`` (the command from the
    cube's history when it has one)."""
    m = re.search(r"(phonation-sweep sweep \S+ --out \S+)", str(history or ""))
    cmd = m.group(1) if m else f"phonation-sweep sweep STUDY --out {path}"
    return f"rerun '{cmd}' to recompute exactly the damaged chunks"


def _damaged_error(path, damage: Damage, history: str = "") -> CubeDamaged:
    return CubeDamaged(f"{path}: {damage.text()}; the cube is damaged: {repair_hint(path, history)}")


def _unverifiable(path) -> CubeUnverifiable:
    return CubeUnverifiable(f"{path}: no checksums (cube format 1, written by an older phonation_sweep): "
                            f"it cannot be verified; rerun the sweep that wrote it to rewrite it")


def _check_tables(tables: dict[str, np.ndarray], expected: dict[str, str], out: list[Damage]) -> None:
    for name, want in expected.items():
        vals = tables.get(name)
        if vals is None:
            out.append(Damage(name, -1, 0, 0, "missing"))
        elif array_checksum(name, -1, vals) != want:
            out.append(Damage(name, -1, 0, 0, "does not match its checksum"))


# -- netCDF --------------------------------------------------------------------------------------
def _open_raw(path) -> xr.Dataset:
    """The netCDF cube ``path`` lazily, values as stored (no CF decoding); one clear line if it is
    missing or not netCDF."""
    if not Path(path).is_file():
        raise FileFormatError(f"{path}: no such cube file")
    try:
        return xr.open_dataset(path, engine="netcdf4", decode_cf=False, mask_and_scale=False)
    except (OSError, ValueError) as exc:
        raise FileFormatError(f"{path}: not a readable cube file ({type(exc).__name__})") from None


def verify_netcdf(path: str | os.PathLike, first_only: bool = False) -> list[Damage]:
    """Every chunk of every variable and the tables of the netCDF cube ``path`` (raw values, as
    stored); CubeUnverifiable if it has no checksums."""
    out: list[Damage] = []
    with _open_raw(path) as raw:
        if "chunk_record" not in raw or raw.attrs.get("cube_format") is None:
            raise _unverifiable(path)
        try:
            records = [json.loads(str(t)) for t in np.asarray(raw["chunk_record"].values).tolist()]
        except (ValueError, OSError, RuntimeError) as exc:
            return [Damage("chunk_record", -1, 0, 0, f"cannot be read ({type(exc).__name__})")]
        nd = raw["status"].ndim if "status" in raw else 0
        n = int(np.prod(raw["status"].shape)) if "status" in raw else 0
        names = sorted({v for r in records for v in r.get("checksums", {})})
        for v in names:
            try:
                a = np.asarray(raw[v].values)
                flat = a.reshape((n,) + a.shape[nd:])
            except (KeyError, ValueError, OSError, RuntimeError) as exc:
                out.append(Damage(v, -1, 0, 0, f"cannot be read ({type(exc).__name__}: {exc})"))
                continue
            for r in records:
                k, lo, hi = r["chunk"], r["start"], r["stop"]
                if array_checksum(v, k, flat[lo:hi]) != r["checksums"].get(v):
                    out.append(Damage(v, k, lo, hi, "does not match its checksum"))
                    if first_only:
                        return out
        expected = json.loads(raw.attrs.get("table_checksums", "{}"))
        tables = {}
        for name in expected:
            try:
                tables[name] = np.asarray(raw[name].values)
            except (KeyError, OSError, RuntimeError):
                pass
        _check_tables(tables, expected, out)
    return out


# -- zarr ----------------------------------------------------------------------------------------
def _zarr_group(path):
    import zarr

    try:
        g = zarr.open_group(str(path), mode="r")
        attrs = dict(g.attrs)
    except Exception as exc:
        raise FileFormatError(f"{path}: not a readable .zarr result ({type(exc).__name__}: {exc})") from None
    if "message" not in g or "status" not in g:
        raise FileFormatError(f"{path}: not a finished sweep result (no status / message table); "
                         f"rerun the sweep to finish it")
    if attrs.get("cube_format") is None:
        raise _unverifiable(path)
    return g, attrs


def _zarr_records(g, batch: int = 1024) -> list[dict | Exception]:
    """Every chunk's record (the exception for one that cannot be read or parsed)."""
    arr = g["chunk_record"]
    out: list[dict | Exception] = []

    def parse(t):
        try:
            return json.loads(str(t))
        except ValueError as exc:
            return exc
    for lo in range(0, arr.shape[0], batch):
        hi = min(lo + batch, arr.shape[0])
        try:
            out += [parse(t) for t in np.asarray(arr[lo:hi]).tolist()]
        except Exception:       # a damaged record: one by one to tell which
            for k in range(lo, hi):
                try:
                    t = arr[k]
                    out.append(parse(t.item() if hasattr(t, "item") else t))
                except Exception as exc:
                    out.append(exc)
    return out


def _point_arrays(g) -> list[str]:
    return sorted(name for name, a in g.arrays() if (a.metadata.dimension_names or (None,))[0] == "point")


def verify_zarr(path: str | os.PathLike, first_only: bool = False, batch: int = 256) -> list[Damage]:
    """Every chunk of every variable and the tables of the ``.zarr`` result ``path``; memory:
    ``batch`` chunks of one variable at a time."""
    g, attrs = _zarr_group(path)
    c, n = int(attrs["chunk_size"]), int(attrs["n_points"])
    records = _zarr_records(g)
    out: list[Damage] = []
    for k, r in enumerate(records):
        if isinstance(r, Exception) or not r or "checksums" not in r:
            out.append(Damage("chunk_record", k, k * c, min(n, (k + 1) * c), "record unreadable or incomplete"))
    bad = {d.chunk for d in out}
    for v in _point_arrays(g):
        arr = g[v]
        for lo_k in range(0, len(records), batch):
            ks = [k for k in range(lo_k, min(lo_k + batch, len(records))) if k not in bad]
            for k, reason in _check_range(arr, v, ks, records, c, n):
                out.append(Damage(v, k, k * c, min(n, (k + 1) * c), reason))
                if first_only:
                    return out
    expected = json.loads(attrs.get("table_checksums", "{}"))
    tables = {}
    for name in expected:
        try:
            tables[name] = np.asarray(g[name][...])
        except Exception:
            pass
    _check_tables(tables, expected, out)
    return out


def _check_range(arr, v: str, ks: list[int], records, c: int, n: int):
    """(chunk, reason) of each chunk of ``ks`` whose values of ``v`` fail their checksum."""
    if not ks:
        return
    lo, hi = ks[0] * c, min(n, (ks[-1] + 1) * c)
    try:
        block = np.asarray(arr[lo:hi])
    except Exception:      # an undecodable chunk in the range: read them one by one
        block = None
    for k in ks:
        a, b = k * c, min(n, (k + 1) * c)
        try:
            vals = block[a - lo:b - lo] if block is not None else np.asarray(arr[a:b])
        except Exception as exc:
            yield k, f"cannot be read ({type(exc).__name__})"
            continue
        if array_checksum(v, k, vals) != records[k]["checksums"].get(v):
            yield k, "does not match its checksum"


class _VerifiedArray:
    """A zarr array seen through dask: each read covers whole sweep chunks and checks them
    (against ``checksums``, one per sweep chunk; None: not checked)."""

    def __init__(self, path, name, arr, checksums: list, c: int, history: str):
        self.path, self.name, self.arr, self.sums, self.c, self.history = path, name, arr, checksums, c, history
        self.shape, self.dtype, self.ndim = tuple(arr.shape), np.dtype(arr.dtype), len(arr.shape)

    def __getitem__(self, key):
        key = key if isinstance(key, tuple) else (key,)
        first = key[0] if key and isinstance(key[0], slice) else slice(None)
        n, c = self.shape[0], self.c
        start, stop, _ = first.indices(n)
        k0, k1 = start // c, max(start // c, -(-stop // c))
        lo, hi = k0 * c, min(n, k1 * c)
        try:
            block = np.asarray(self.arr[lo:hi])
        except Exception:       # an undecodable piece: chunk by chunk, to name it
            block = None
        if block is None:
            block = np.empty((hi - lo,) + self.shape[1:], dtype=self.dtype)
            for k in range(k0, k1):
                a, b = k * c, min(n, (k + 1) * c)
                try:
                    block[a - lo:b - lo] = np.asarray(self.arr[a:b])
                except Exception as exc:
                    raise _damaged_error(self.path, Damage(self.name, k, a, b, f"cannot be read ({type(exc).__name__})"),
                                         self.history) from None
        for k in range(k0, k1) if self.sums is not None else ():
            a, b = k * c, min(n, (k + 1) * c)
            if array_checksum(self.name, k, block[a - lo:b - lo]) != self.sums[k]:
                raise _damaged_error(self.path, Damage(self.name, k, a, b, "does not match its checksum"),
                                     self.history)
        return block[(slice(start - lo, stop - lo),) + tuple(key[1:])]


def open_zarr_result(path: str | os.PathLike, checked: bool = False) -> xr.Dataset:
    """A finished ``.zarr`` result as the cube's Dataset (axes as dimensions), lazily; every chunk
    is checked when it is read, the tables and coordinates at once (``checked``: nothing is, the
    caller has just verified it all)."""
    import dask.array as da

    g, attrs = _zarr_group(path)
    c, shape, dims = int(attrs["chunk_size"]), tuple(attrs["shape"]), tuple(attrs["dims"])
    history = str(attrs.get("history", ""))
    records = [] if checked else _zarr_records(g)
    for k, r in enumerate(records):
        if isinstance(r, Exception) or "checksums" not in r:
            n = int(attrs["n_points"])
            raise _damaged_error(path, Damage("chunk_record", k, k * c, min(n, (k + 1) * c),
                                              "record unreadable or incomplete"), history)
    expected = json.loads(attrs.get("table_checksums", "{}"))
    small, problems = {}, []
    for name, a in g.arrays():
        dn = tuple(a.metadata.dimension_names or ())
        if dn[:1] not in (("point",), ("chunk",)):
            small[name] = (dn, np.asarray(a[...]), dict(a.attrs))
    if not checked:
        _check_tables({k: v[1] for k, v in small.items()}, expected, problems)
    if problems:
        raise _damaged_error(path, problems[0], history)
    out = {}
    for v in _point_arrays(g):
        if v == "flat_index":
            continue
        arr = g[v]
        va = _VerifiedArray(path, v, arr, None if checked else [r["checksums"].get(v) for r in records], c, history)
        step = max(c, (arr.chunks[0] // c) * c)       # the stored chunk (a whole number of sweep chunks)
        lazy = da.from_array(va, chunks=(step,) + va.shape[1:], asarray=True, lock=False, fancy=False,
                             name=f"verified-{v}-{abs(hash(str(path)))}",
                             meta=np.empty((0,) * va.ndim, dtype=va.dtype))
        dn = tuple(arr.metadata.dimension_names)
        out[v] = (dims + dn[1:], lazy.reshape(shape + va.shape[1:]), dict(arr.attrs))
    coords = {}
    for name, (dn, vals, at) in small.items():
        if dn == (name,):
            coords[name] = (dn, vals, at)
        else:
            out[name] = (dn, np.array([str(x) for x in vals.tolist()], dtype=object).astype(str)
                         if vals.dtype.kind in "OT" else vals, at)
    keep = {k: v for k, v in attrs.items() if k not in ("shape", "dims")}
    return xr.Dataset(out, coords=coords, attrs=keep)


# -- any cube ------------------------------------------------------------------------------------
def verify_cube(path: str | os.PathLike, first_only: bool = False) -> list[Damage]:
    """All damage in the cube ``path`` ([] if intact); CubeUnverifiable without checksums."""
    return verify_zarr(path, first_only) if is_zarr_result(path) else verify_netcdf(path, first_only)


def open_verified(path: str | os.PathLike, what: str = "cube file", checked: bool = False) -> xr.Dataset:
    """Open a cube for reading, verified: a netCDF cube is checked whole first (CubeDamaged at the
    first damage), a ``.zarr`` result chunk by chunk as it is read.  A cube without checksums
    (format 1) is opened with a one-line warning.  Flags stay integer codes.  ``checked``: the
    caller has just verified all of it (:func:`verify_cube`, under the writer lock), so nothing is
    checked twice."""
    from ..io.output import open_netcdf

    if is_zarr_result(path):
        if not Path(path).is_dir():
            raise FileFormatError(f"{path}: no such {what}")
        return open_zarr_result(path, checked)
    if checked:
        ds = open_netcdf(path, what)
        return ds.drop_vars([v for v in ("chunk_record",) if v in ds])
    try:
        damage = verify_netcdf(path, first_only=True)
    except CubeUnverifiable as exc:
        if str(path) not in _WARNED:
            _WARNED.add(str(path))
            print(f"warning: {exc}", file=sys.stderr, flush=True)
        return open_netcdf(path, what)
    ds = open_netcdf(path, what)
    if damage:
        history = str(ds.attrs.get("history", ""))
        ds.close()
        raise _damaged_error(path, damage[0], history)
    return ds.drop_vars("chunk_record")


def format_of(attrs) -> int:
    """The cube format of a cube's attributes (1: before checksums)."""
    try:
        return int(attrs.get("cube_format", 1))
    except (TypeError, ValueError):
        return 1


__all__ = ["CUBE_FORMAT", "CubeDamaged", "CubeUnverifiable", "Damage", "open_verified", "open_zarr_result",
           "verify_cube", "format_of"]
