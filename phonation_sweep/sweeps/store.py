"""The checkpoint store of a sweep: a zarr group (format 3) that verifies itself.

Layout (flat over the points of the study, in C order; one zarr chunk = one sweep chunk)::

    <store>/zarr.json              group attributes: spec_hash, n_points, chunk_size, layout
    <store>/<var>                  one array per variable of cube.Layout over (point[, run])
    <store>/flat_index             the point index written with each chunk (-1: never written)
    <store>/chunk_record           one JSON text per chunk (dim chunk), written after its data

A chunk's record holds the spec hash, chunk index, point range, completeness, the engine that
computed it, its messages and the checksum of each of its arrays as written
(:func:`checksums.chunk_checksums`, the same that travel with the finished cube).  A chunk counts
as done only if its record parses, names this study and chunk, and its arrays read back
(decompress) with the recorded checksums (which cover the point index, so every status was set
when it was written); anything else (a truncated, empty or random-bytes file, a
chunk copied from elsewhere, a short array) is reported by :meth:`CheckpointStore.verify` and the
chunk is computed again.

Only the client writes here: workers return their chunk's arrays (:class:`ChunkResult`).
"""
from __future__ import annotations

import asyncio
import json
import os
import shutil
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from .checksums import CUBE_FORMAT, chunk_checksums, table_checksums
from .cube import UNSET, Layout, MessageTableBuilder


class StoreError(RuntimeError):
    """A store that cannot be used (e.g. it holds another study); printed as ``error: ...``."""

    user_facing = True


def is_zarr_result(out: str | os.PathLike) -> bool:
    """``--out X.zarr``: the checkpoint store itself is the result (no netCDF, no cube in memory)."""
    return str(out).rstrip("/").endswith(".zarr")


@dataclass
class ChunkResult:
    """What a task sends back: chunk ``k``'s arrays (first axis: its points) and messages as
    ``(local point index, run index or -1, text)``."""
    k: int
    spec_hash: str
    flat_index: np.ndarray
    arrays: dict[str, np.ndarray]
    messages: list[tuple[int, int, str]] = field(default_factory=list)
    seconds: float = 0.0        # the task's compute time (stall detection)

    @property
    def n(self) -> int:
        return len(self.flat_index)


class CheckpointStore:
    """The zarr store of one study at ``path`` (created on first use)."""

    def __init__(self, path: str | os.PathLike, study, create: bool = True):
        import zarr

        self.path, self.study, self.layout = Path(path), study, Layout(study)
        self.names = self.layout.all_vars
        from .shards import recover

        recover(self.path)
        if (self.path / "zarr.json").exists():
            try:
                self.group = zarr.open_group(str(self.path), mode="r+")
                held = self.group.attrs.get("spec_hash")
            except Exception as exc:
                raise StoreError(f"{self.path}: not a readable checkpoint store ({type(exc).__name__}: {exc})") from None
            if held != study.spec_hash:
                raise StoreError(f"{self.path} holds study hash {held!r}, not {study.spec_hash!r} of study "
                                 f"{study.name!r}: remove it or choose another output")
        elif create:
            if self.path.exists() and (not self.path.is_dir() or any(self.path.iterdir())):
                raise StoreError(f"{self.path} exists and is not a checkpoint store")
            self.group = self._create()
            self.created = True
        else:
            raise StoreError(f"{self.path}: no checkpoint store")
        self._arrays: dict[str, Any] = {}
        self.damaged: list[int] = []    # chunks that failed their check in the last verify()

    created = False     # True if this object created the store (see remove_if_empty)

    def _array(self, name: str):
        """The zarr array ``name`` (opened once: each open reads its metadata)."""
        if name not in self._arrays:
            self._arrays[name] = self.group[name]
        return self._arrays[name]

    def _set(self, sl: slice, values: dict[str, np.ndarray]) -> None:
        """Write several arrays' regions concurrently (one round trip through zarr's event loop)."""
        from zarr.core.sync import sync

        arrs = [(self._array(v)._async_array, a) for v, a in values.items()]

        async def put():
            await asyncio.gather(*(arr.setitem(sl, a) for arr, a in arrs))
        sync(put())

    def _get(self, sl: slice, names: list[str]) -> dict[str, np.ndarray]:
        from zarr.core.sync import sync

        arrs = [self._array(v)._async_array for v in names]

        async def get():
            return await asyncio.gather(*(arr.getitem(sl) for arr in arrs))
        return {v: np.asarray(a) for v, a in zip(names, sync(get()))}

    # -- creation ---------------------------------------------------------------------------
    def _create(self):
        """Create the store under a temporary name and rename it into place, so that a store is
        either complete (group and every array) or absent: a crash never leaves one that blocks."""
        import zarr

        tmp = self.path.with_name(f".{self.path.name}.creating-{os.getpid()}")
        shutil.rmtree(tmp, ignore_errors=True)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        try:
            self._create_at(tmp)
            if self.path.is_dir():
                self.path.rmdir()       # an empty directory (checked by the caller)
            os.rename(tmp, self.path)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        return zarr.open_group(str(self.path), mode="r+")

    def _create_at(self, where: Path):
        import zarr

        st, lay = self.study, self.layout
        n, c = st.n_points, st.chunk_size
        g = zarr.open_group(str(where), mode="w-", zarr_format=3)
        g.attrs.update(spec_hash=st.spec_hash, study_name=st.name, n_points=n, chunk_size=c,
                       shape=list(st.shape), dims=list(st.dims), n_runs=lay.n_runs,
                       comment="phonation_sweep checkpoint: flat C-order points; see chunk_record")
        rdim = st.nonlinear.run_dim if st.nonlinear is not None else "run"
        for v in lay.point_vars:
            flag = lay.is_flag(v)
            g.create_array(v, shape=(n,), chunks=(c,), dtype="int8" if flag else "float64",
                           fill_value=UNSET if flag else np.nan, dimension_names=["point"])
        for v in lay.run_vars:
            flag = lay.is_flag(v)
            g.create_array(v, shape=(n, lay.n_runs), chunks=(c, lay.n_runs), dtype="int8" if flag else "float64",
                           fill_value=UNSET if flag else np.nan, dimension_names=["point", rdim])
        g.create_array("flat_index", shape=(n,), chunks=(c,), dtype="int64", fill_value=-1,
                       dimension_names=["point"])
        g.create_array("chunk_record", shape=(st.n_chunks,), chunks=(1,), dtype=str, fill_value="",
                       dimension_names=["chunk"])
        return g

    # -- writing ----------------------------------------------------------------------------
    def write(self, res: ChunkResult, engine: str = "", redone: str = "") -> None:
        """Check a task's result against the study and save it in its region, then its record
        (with ``redone``: why this chunk was computed again, e.g. ``damaged``)."""
        st, k = self.study, res.k
        want = st.chunk_indices(k)
        sl = slice(want.start, want.stop)
        if res.spec_hash != st.spec_hash:
            raise StoreError(f"chunk {k}: result of study hash {res.spec_hash}, not {st.spec_hash}")
        if not np.array_equal(res.flat_index, np.arange(want.start, want.stop)):
            raise StoreError(f"chunk {k}: result holds points {res.flat_index[:3]}..., not {want}")
        for v in self.names:
            a = res.arrays.get(v)
            expect = (len(want),) + ((self.layout.n_runs,) if v in self.layout.run_vars else ())
            if a is None or a.shape != expect:
                raise StoreError(f"chunk {k}: array {v} has shape {None if a is None else a.shape}, not {expect}")
        if (res.arrays["status"] == UNSET).any():
            raise StoreError(f"chunk {k}: a point has no status")
        self._set(sl, {**{v: res.arrays[v] for v in self.names}, "flat_index": res.flat_index})
        record = {"spec_hash": st.spec_hash, "chunk": k, "start": want.start, "stop": want.stop,
                  "complete": True, "engine": engine, "messages": [list(m) for m in res.messages],
                  "checksums": chunk_checksums(k, {**res.arrays, "flat_index": res.flat_index},
                                               self.names + ["flat_index"])}
        if redone:
            record["redone"] = redone
        self._array("chunk_record")[k] = json.dumps(record)

    # -- reading and checking ---------------------------------------------------------------
    def _record(self, k: int, text: str | None = None) -> dict | None:
        if text is None:
            text = self._array("chunk_record")[k]
            text = text.item() if hasattr(text, "item") else text
        if not text:
            return None
        return json.loads(text)

    def _record_texts(self, batch: int = 512):
        """Every chunk's record text in chunk order ("" if none; the exception if it cannot be
        read), read ``batch`` at a time so that memory does not grow with the number of chunks."""
        arr = self._array("chunk_record")
        for lo in range(0, self.study.n_chunks, batch):
            hi = min(lo + batch, self.study.n_chunks)
            try:
                yield from (str(t) for t in np.asarray(arr[lo:hi]).tolist())
            except Exception:  # a damaged record: read them one by one to tell which
                for k in range(lo, hi):
                    try:
                        t = arr[k]
                        yield str(t.item() if hasattr(t, "item") else t)
                    except Exception as exc:
                        yield exc

    def read_chunk(self, k: int, record_text: str | Exception | None = None
                   ) -> tuple[dict, np.ndarray, dict[str, np.ndarray]]:
        """(record, flat_index, arrays) of chunk ``k`` after checking them; LookupError if it was
        never saved, another exception with the reason if it fails its check."""
        st = self.study
        want = st.chunk_indices(k)
        sl = slice(want.start, want.stop)
        if isinstance(record_text, Exception):
            raise record_text
        rec = self._record(k, record_text)
        if rec is None:
            raise LookupError("not computed")
        if rec.get("spec_hash") != st.spec_hash or rec.get("chunk") != k or not rec.get("complete"):
            raise ValueError(f"record names chunk {rec.get('chunk')!r} of study {rec.get('spec_hash')!r}")
        arrays = self._get(sl, self.names + ["flat_index"])
        flat = arrays.pop("flat_index")
        if not np.array_equal(flat, np.arange(want.start, want.stop)):
            raise ValueError("its points are not the chunk's points")
        self._check_sums(k, rec, {**arrays, "flat_index": flat})
        if (arrays["status"] == UNSET).any():
            raise ValueError("a point has no status")
        return rec, flat, arrays

    def _check_sums(self, k: int, rec: dict, arrays: dict[str, np.ndarray]) -> None:
        """ValueError if chunk ``k``'s ``arrays`` (with ``flat_index``) do not match its record."""
        want = rec.get("checksums")
        if not isinstance(want, dict):
            raise ValueError("its record has no checksums (written by an older phonation_sweep)")
        bad = [v for v, s in chunk_checksums(k, arrays, self.names + ["flat_index"]).items() if want.get(v) != s]
        if bad:
            raise ValueError(f"its arrays do not match the recorded checksums ({', '.join(bad)})")

    def _part_name(self, k: int) -> str:
        return f"{self.path}/chunk {k} (points {self.study.chunk_indices(k).start}-{self.study.chunk_indices(k).stop - 1})"

    def verify(self, warn: Callable[[str], None] | None = None) -> list[int]:
        """Chunk numbers still to compute.  A chunk that fails its check is named in one warning
        line (``warn``, default :func:`warnings.warn`) and its record cleared."""
        warn = warn or (lambda msg: warnings.warn(msg, stacklevel=3))
        todo, self.damaged = [], []
        for k, text in enumerate(self._record_texts()):
            try:
                self.read_chunk(k, text)
            except LookupError:
                todo.append(k)
            except Exception as exc:
                reason = str(exc) if isinstance(exc, ValueError) else f"{type(exc).__name__}: {exc}"
                warn(f"checkpoint part {self._part_name(k)} fails its check ({reason}); computing it again")
                self._clear(k)
                todo.append(k)
                self.damaged.append(k)
        return todo

    def has_records(self) -> bool:
        """True if any chunk was ever saved here."""
        return any(t for t in self._record_texts() if not isinstance(t, Exception))

    def remove_if_empty(self) -> bool:
        """Remove the store if this object created it and no chunk was saved (a run that computed
        nothing leaves nothing behind); True if removed."""
        if self.created and self.path.exists() and not self.has_records():
            self.remove()
            return True
        return False

    def _clear(self, k: int) -> None:
        try:
            self._array("chunk_record")[k] = ""
        except Exception:  # a record file that cannot even be overwritten through zarr
            (self.path / "chunk_record" / "c" / str(k)).unlink(missing_ok=True)

    def read_all(self) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
        """Every variable (flat, in memory) and the message table, all chunks checked."""
        data = self._get(slice(None), self.names + ["flat_index"])
        flat = data.pop("flat_index")

        def check(k, rec):
            sl = slice(*_range(self.study.chunk_indices(k)))
            try:
                if rec is None:
                    raise ValueError("missing")
                self._check_sums(k, rec, {"flat_index": flat[sl], **{v: data[v][sl] for v in self.names}})
            except ValueError:
                raise StoreError(f"checkpoint part {self._part_name(k)} is missing or fails its check") from None
        return data, self._scan_records(check)

    def messages(self) -> dict[str, np.ndarray]:
        """The message table from the chunk records (records checked by :meth:`verify`)."""
        def check(k, rec):
            if rec is None:
                raise StoreError(f"checkpoint part {self._part_name(k)} is missing")
        return self._scan_records(check)

    def _scan_records(self, check) -> dict[str, np.ndarray]:
        """The message table of every chunk's record (``check(k, record)`` first); sets
        ``chunk_engines`` (engine -> chunks) and ``chunk_redone`` (reason -> chunks recomputed)."""
        table, engines, redone, info = MessageTableBuilder(), {}, {}, []
        for k, text in enumerate(self._record_texts()):
            rec = None if isinstance(text, Exception) else self._record(k, text)
            check(k, rec)
            start = self.study.chunk_indices(k).start
            table.add(start, rec["messages"])
            engine = rec.get("engine") or "unknown"
            engines[engine] = engines.get(engine, 0) + 1
            if rec.get("redone"):
                redone[rec["redone"]] = redone.get(rec["redone"], 0) + 1
            info.append((engine, rec.get("redone") or ""))
        self.chunk_engines, self.chunk_redone, self.chunk_info = engines, redone, info
        return table.table()

    # -- the store as the result ------------------------------------------------------------
    def finalize(self, attrs: dict[str, Any]) -> None:
        """Make the store a self-describing result: axis coordinates, message table, CF attributes
        and flag attributes on the arrays, the checksums of the tables; chunk by chunk, never the
        whole cube in memory.  Every chunk is checked once more as it is read back (memory: one
        chunk), so a chunk saved by this run is verified after it was written."""
        from .cube import variable_attrs

        st, lay = self.study, self.layout
        for k, text in enumerate(self._record_texts()):
            try:
                self.read_chunk(k, text)
            except Exception as exc:
                raise StoreError(f"checkpoint part {self._part_name(k)} is missing or fails its check "
                                 f"({exc}); the result is not finished") from None
        va = {k: _json_attrs(v) for k, v in variable_attrs(st).items()}
        for v in self.names:
            self._array(v).attrs.update(va[v])
        table = self.messages()
        tables = {}
        for name, dim in (("message", "message_row"), ("message_point", "message_entry"),
                          ("message_run", "message_entry"), ("message_id", "message_entry")):
            vals = table[name].astype(str) if name == "message" else table[name]
            tables[name] = self._small_array(name, vals, dim, va[name], str if name == "message" else vals.dtype)
        for a in st.axes:
            tables[a.name] = self._small_array(a.name, np.asarray(a.values, dtype=float), a.name, va[a.name])
        if st.nonlinear is not None:
            rdim = st.nonlinear.run_dim
            tables[rdim] = self._small_array(rdim, np.asarray(st.nonlinear.run_values, dtype=float), rdim, va[rdim])
        self.group.attrs.update(_json_attrs({
            **attrs, "chunk_engines": json.dumps(self.chunk_engines), "chunk_redone": json.dumps(self.chunk_redone),
            "cube_format": CUBE_FORMAT, "table_checksums": json.dumps(table_checksums(tables))}))
        self.compact()

    def compact(self) -> None:
        """Rewrite the finished store with shards (:mod:`phonation_sweep.sweeps.shards`)."""
        import zarr

        from .shards import compact_store

        self._arrays = {}
        compact_store(self.path, self.study.chunk_size)
        self.group = zarr.open_group(str(self.path), mode="r+")

    def _small_array(self, name: str, vals: np.ndarray, dim: str, attributes: dict, dtype=None) -> np.ndarray:
        """Write a whole small array (table or coordinate) in one chunk; return what was written."""
        arr = self.group.create_array(name, shape=vals.shape, chunks=(max(1, len(vals)),),
                                      dtype=dtype or vals.dtype, dimension_names=[dim], overwrite=True,
                                      attributes=attributes)
        if len(vals):
            arr[...] = vals
        return vals

    def remove(self) -> None:
        shutil.rmtree(self.path, ignore_errors=True)


def _range(r: range) -> tuple[int, int]:
    return r.start, r.stop


def _json_attrs(attrs: dict[str, Any]) -> dict[str, Any]:
    out = {}
    for k, v in attrs.items():
        if isinstance(v, np.ndarray):
            v = v.tolist()
        elif isinstance(v, np.generic):
            v = v.item()
        out[k] = v
    return out
