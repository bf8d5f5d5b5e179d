"""Run a study over its grid: points in chunks, each chunk a task, results saved as they come.

* The grid is flattened in C order and cut into chunks of ``study.chunk_size`` points.  A chunk
  is one task (on a dask.distributed cluster or in-process) that evaluates its points and
  returns their arrays (:class:`store.ChunkResult`); workers never touch the output path.  A
  point that raises is caught inside the task and recorded as ``failed`` with its message.
* This process saves each result in the checkpoint store (:mod:`phonation_sweep.sweeps.store`, zarr) as
  soon as it arrives and releases the task, so a worker lost later costs nothing finished.
* Rerunning checks every saved chunk and computes only what is missing or fails its check (named
  in one warning line); the store is per spec hash, so a changed study never reuses stale parts.
* When every chunk is there, the cube (:mod:`phonation_sweep.sweeps.cube`) is assembled from the store
  and written atomically with netCDF4, and the store is removed (unless ``keep_parts``).  With an
  output ending in ``.zarr`` the store itself is the result (for grids too large for memory).

:func:`evaluate_point` is the pure function of one point; a point of a sweep equals calling it
(or the solvers directly) with the same parameters.
"""
from __future__ import annotations

import json
import math
import os
import sys
import time
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np
import xarray as xr

from ..io.interrupts import caused_by_interrupt
from ..io.progress import WarmRate, format_rate
from .cube import CRITICALITY_VARS, THRESHOLD_VARS, Layout, build_cube, encode_flag  # noqa: F401
from ..physics.families import family_of, is_family
from ..physics.params import ParameterError
from .store import CheckpointStore, ChunkResult, is_zarr_result  # noqa: F401 (is_zarr_result: re-exported)
from .study import Study

class SweepError(RuntimeError):
    """A sweep that cannot run (e.g. no scheduler at the given address, or one whose TLS
    certificate does not verify); printed as ``error: ...``."""

    user_facing = True


PointFn = Callable[[Study, Mapping[str, float]], dict]


# -- one point ---------------------------------------------------------------------------------
def evaluate_point(study: Study, values: Mapping[str, float]) -> dict[str, Any]:
    """Everything the study asks for at axis values ``values`` (SI).

    Returns a dict with ``status`` / ``message``, the threshold keys of
    ``ThresholdResult.to_dict()`` (if ``[threshold]``), and for nonlinear runs lists over the
    run dimension: ``U0_run`` [m/s], ``run_status``, ``run_message`` and one list per measure.
    ``status`` is the threshold status (ok / none / failed), or for a nonlinear-only study
    ``failed`` if any run failed; invalid parameters give ``failed`` with the reason.
    """
    from ..physics.model import Model

    try:
        model = study.params_at(values)
        if not is_family(model):   # a model family's params go as they are
            model = Model.from_params(model)   # built once for threshold and runs
    except ParameterError as exc:
        return {"status": "failed", "message": f"invalid parameters: {exc}"}
    out: dict[str, Any] = {"status": "ok", "message": ""}
    if study.threshold is not None:
        from ..solvers.threshold import find_threshold

        # the cube stores no critical-mode description (``extra``): leave it out
        res = find_threshold(model, **study.threshold.kwargs(), mode=False).to_dict()
        out.update(res)
        if study.threshold.sensitivities:   # dU0_crit_d<name> (sensitivity_study.py)
            from .sensitivity_columns import sensitivity_columns, sensitivity_output
            out.update(sensitivity_columns(res["extra"].get("sensitivities", {}), study.threshold.sensitivities,
                                           sensitivity_output(study.base)))
    if study.nonlinear is not None:
        wanted = study.nonlinear.applies(values)
        crit = out.get("P_lung_crit" if study.nonlinear.drive == "P_lung" else "U0_crit", math.nan)
        runs = [_run(study, model, v, crit) if wanted else _skipped(study)
                for v in study.nonlinear.run_values]
        for key in runs[0]:
            out[key] = [r[key] for r in runs]
        if study.threshold is None and "failed" in out["run_status"]:
            out["status"] = "failed"
            out["message"] = "; ".join(m for m in out["run_message"] if m)
    if study.bifurcation is not None:     # periodic-orbit branch (bifurcation_study.py)
        from .bifurcation_study import bifurcation_point
        from ..solvers.threshold import ThresholdResult

        th = ThresholdResult(**{k: out[k] for k in ThresholdResult.__dataclass_fields__}) \
            if study.threshold is not None else None
        out.update(bifurcation_point(model, study.bifurcation, th))
    return out


def _skipped(study: Study) -> dict[str, Any]:
    """A run left out by ``[nonlinear] where``."""
    res = {"U0_run": math.nan, "run_status": "skipped", "run_message": "outside [nonlinear] where",
           "run_state": "", "run_validity": "valid"}
    res.update({m: math.nan for m in study.nonlinear.measures})
    return res


def _run(study: Study, model, value: float, U0_crit: float) -> dict[str, Any]:
    """One nonlinear run at ``value`` (U0 [m/s] or U0/U0_crit; for the drive P_lung, P_lung [Pa] or
    P_lung/P_lung_crit, ``U0_crit`` then being P_lung_crit) and its vibration measures."""
    nl = study.nonlinear
    res = {**_skipped(study), "run_status": "failed", "run_message": ""}
    U0 = value * U0_crit if nl.relative else value
    if not math.isfinite(U0):
        res.update(run_status="none", run_message=f"no threshold {nl.drive}_crit to scale {nl.drive} from")
        return res
    pressure = nl.drive == "P_lung"
    res["U0_run"] = math.nan if pressure else U0
    try:
        from ..analysis.measures import vibration_measures
        from ..solvers.simulate import simulate

        if pressure:    # U0_run: the run's mean reference flow velocity (the threshold's U0_crit convention)
            ds = simulate(model, None, nl.duration, P_lung=U0, **nl.kwargs())
        else:
            ds = simulate(model, U0, nl.duration, **nl.kwargs())
        status = ds.attrs.get("status", "ok")
        if status != "ok":
            res["run_message"] = f"{status}: {ds.attrs.get('message', '')}".rstrip(": ")
            return res
        from ..analysis.voice import PRAAT_KEYS
        meas = vibration_measures(ds, praat=any(m in PRAAT_KEYS for m in nl.measures))   # Praat only if stored
        if pressure and hasattr(model, "flow_factor"):   # (a model family has no U0)
            res["U0_run"] = float(meas["mean_flow"]) / (2 * model.params.geometry.h * model.flow_factor)
        for m in nl.measures:
            res[m] = float(meas[m])  # flags (regular, settled) as 1.0 / 0.0
        res["run_state"] = str(meas.get("state", ""))
        res["run_status"] = "ok"
        if meas["validity"]["state"] == "out_of_validity":   # numbers kept, flagged with the reasons
            res["run_validity"] = res["run_status"] = "out_of_validity"   # never counted ok
            res["run_message"] = "out_of_validity: " + "; ".join(meas["validity"]["reasons"])
    except Exception as exc:  # recorded, the sweep goes on
        if caused_by_interrupt(exc):
            raise
        res["run_message"] = f"{type(exc).__name__}: {exc}"
    return res


# -- chunks ------------------------------------------------------------------------------------
def parts_dir(out: str | os.PathLike) -> Path:
    """Directory of the checkpoint stores of the cube ``out`` (one per study version)."""
    return Path(str(out) + ".parts")


def checkpoint_path(study: Study, out: str | os.PathLike) -> Path:
    """The zarr checkpoint store of ``study`` for the output ``out``."""
    if is_zarr_result(out):
        return Path(out)
    return parts_dir(out) / f"{study.spec_hash}.zarr"


def _encode_point(lay: Layout, res: Mapping[str, Any]) -> dict[str, Any]:
    """One point's values in the store's types (floats, int8 flag codes); raises on bad values."""
    row: dict[str, Any] = {}
    for v in lay.point_floats:
        row[v] = float(res.get(v, math.nan))
    for v in lay.point_flags:
        row[v] = encode_flag(v, str(res.get(v, "")))
    nr = lay.n_runs
    default_run = "failed" if res.get("status") == "failed" else ""
    for v in lay.run_floats:
        vals = res.get(v, [math.nan] * nr)
        row[v] = [float(x) for x in vals]
    for v in lay.run_flags:
        vals = res.get(v, [{"run_status": default_run, "run_validity": "valid"}.get(v, "")] * nr)
        row[v] = [encode_flag(v, str(x)) for x in vals]
    for v in lay.run_vars:
        if len(row[v]) != nr:
            raise ValueError(f"{v} has {len(row[v])} values for {nr} runs")
    return row


def run_chunk(study: Study, k: int, point_fn: PointFn | None = None) -> ChunkResult:
    """Evaluate the points of chunk ``k`` and return their arrays (nothing is written here).

    Exceptions of a point are recorded as ``failed`` with the message (BaseException such as
    KeyboardInterrupt still stops the chunk, which then returns nothing).
    """
    fn = point_fn or evaluate_point
    t0 = time.perf_counter()
    idx = study.chunk_indices(k)
    lay = Layout(study)
    arrays = lay.empty(len(idx))
    messages: list[tuple[int, int, str]] = []
    for i, flat in enumerate(idx):
        try:
            res = fn(study, study.point(flat))
            row = _encode_point(lay, res)
            point_msg = "; ".join(m for m in (str(res.get("message") or ""),
                                              str(res.get("bifurcation_message") or "")) if m)
            msgs = [(i, -1, point_msg)]
            msgs += [(i, j, str(m or "")) for j, m in enumerate(res.get("run_message") or [])]
        except Exception as exc:  # the point fails, the chunk goes on
            if caused_by_interrupt(exc):   # Ctrl-C inside compiled code: stop, write nothing
                raise
            row = _encode_point(lay, {"status": "failed"})
            msgs = [(i, -1, f"{type(exc).__name__}: {exc}")]
        for v, val in row.items():
            arrays[v][i] = val
        messages += [m for m in msgs if m[2]]
    return ChunkResult(k, study.spec_hash, np.asarray(idx, dtype=np.int64), arrays, messages,
                       seconds=time.perf_counter() - t0)


def missing_chunks(study: Study, out: str | os.PathLike) -> list[int]:
    """Chunk numbers not (validly) in the checkpoint store of ``study`` for ``out``."""
    path = checkpoint_path(study, out)
    if not (path / "zarr.json").exists():
        return list(range(study.n_chunks))
    return CheckpointStore(path, study).verify(warn=lambda msg: None)


# -- progress ----------------------------------------------------------------------------------
class Progress:
    """Prints ``points done of total`` and the time left to stderr, at most every ``interval`` s.
    The rate is timed from the first finished chunk on (the first one also pays for starting the
    workers and compiling the kernels); until then the line says ``estimating``."""

    def __init__(self, name: str, total: int, done: int = 0, interval: float = 3.0, stream=None,
                 enabled: bool = True, clock=time.monotonic):
        self.name, self.total, self.done, self.interval = name, total, done, interval
        self.enabled, self.clock = enabled, clock
        self.rate = WarmRate(total)
        self.t0 = self.last = clock()
        self.stream = stream if stream is not None else sys.stderr
        if done:
            self._print(f"resuming, {done} of {total} points already done")

    def update(self, n: int) -> None:
        self.done += n
        now = self.clock()
        first = self.rate.warm is None
        est = self.rate.update(now, self.done)
        if first or now - self.last >= self.interval or self.done >= self.total:
            self.last = now
            head = f"{self.done}/{self.total} points ({100 * self.done / self.total:.0f}%), "
            if self.done >= self.total:
                speed = f"{_fmt_time(0)} left"
            elif est is not None:
                speed = f"{format_rate(est[0], 'points')}, {_fmt_time(est[1])} left"
            else:
                speed = "estimating the time left (the first chunk includes start-up and compilation)"
            self._print(f"{head}{speed}, {_fmt_time(now - self.t0)} elapsed")

    def note(self, text: str) -> None:
        """A line of its own (e.g. what was redone)."""
        self._print(text)

    def stalled(self, n_left: int, wait: float, median: float) -> None:
        """``waiting on 1 chunk for 27 s`` (at most every ``interval`` s): no chunk has finished
        for several times the median chunk time ``median`` [s]."""
        now = self.clock()
        if now - self.last >= self.interval:
            self.last = now
            self._print(f"{self.done}/{self.total} points; waiting on {n_left} chunk{'s' * (n_left != 1)} for "
                        f"{wait:.0f} s (a chunk takes {median:.2g} s; a worker may be stopped or overloaded)")

    def _print(self, text: str) -> None:
        if self.enabled:
            print(f"[sweep {self.name}] {text}", file=self.stream, flush=True)


def _fmt_time(t: float) -> str:
    if not math.isfinite(t):
        return "?"
    t = int(round(t))
    return f"{t // 3600}h{t % 3600 // 60:02d}m" if t >= 3600 else (f"{t // 60}m{t % 60:02d}s" if t >= 60 else f"{t}s")


# -- running -----------------------------------------------------------------------------------
def run_sweep(study: Study, out: str | os.PathLike, *, serial: bool = False, workers: int = 2,
              scheduler: str | None = None, client=None, point_fn: PointFn | None = None,
              keep_parts: bool = False, progress: bool = True, history: str | None = None,
              allow_large: bool = False, redo: Mapping[int, str] | None = None,
              security=None) -> Path:
    """Compute every missing chunk of ``study``, assemble the cube and write it to ``out``.

    Parameters
    ----------
    study : the parsed study
    out : path of the netCDF cube (checkpoint in ``<out>.parts/<spec hash>.zarr``); or a path
        ending in ``.zarr``: the checkpoint store is kept as the result, never held in memory
    serial : evaluate in this process (no dask)
    workers : number of worker processes (1 thread each) of the LocalCluster started by default
    scheduler : address of an existing dask scheduler (e.g. of a dask-jobqueue cluster), ``tcp://``
        or ``tls://HOST:PORT`` (then with ``security``, or dask's ``distributed.comm.tls`` configuration)
    client : an existing ``distributed.Client`` (overrides ``workers`` and ``scheduler``)
    point_fn : function ``(study, values) -> dict`` replacing :func:`evaluate_point` (testing)
    keep_parts : keep the checkpoint store after the netCDF cube is written
    progress : print progress lines to stderr (the first gives the size: points, chunks, store)
    history : text for the cube's ``history`` attribute (e.g. the command line)
    allow_large : run more than :data:`size.LARGE_POINTS` points
    redo : chunk -> why it is computed again (e.g. ``damaged in the cube``), for the record
    security : a ``distributed.security.Security`` for ``scheduler``, e.g.
        :func:`phonation_sweep.sweeps.cluster.tls_security` (a scheduler whose certificate does
        not verify is refused); the local cluster listens on 127.0.0.1 only, without a dashboard

    The size is checked before anything is created (:func:`size.check_size`); the output's writer
    lock (:mod:`lock`) is held for the run.  Workers only compute: each task returns its chunk's
    arrays, which this process checks and saves in the store, then releases the task's result, so
    a lost worker costs only unfinished chunks and workers need no access to ``out``.  A run that
    fails for an outside reason (full disk, read-only output, lost scheduler or workers) raises
    :class:`faults.SweepFailed` (one line; the chunks saved stay) and leaves no empty store.
    """
    from .lock import writer_lock
    from .size import check_size

    out = Path(out).absolute()
    plan = check_size(study, out, allow_large)
    if progress:
        print(f"[sweep {study.name}] {plan.line()}", file=sys.stderr, flush=True)
    with writer_lock(out, history or ""):
        return _run_locked(study, out, serial, workers, scheduler, client, point_fn, keep_parts, progress,
                           history, redo, security)


def _run_locked(study, out, serial, workers, scheduler, client, point_fn, keep_parts, progress, history,
                redo, security=None) -> Path:
    from .collect import Saver, quiet_client_log
    from .faults import SweepFailed, as_failure

    store = saver = None
    try:
        store = CheckpointStore(checkpoint_path(study, out), study)
        todo = store.verify(warn=_warn)
        reasons = {k: "damaged" for k in store.damaged}
        reasons.update({k: why for k, why in (redo or {}).items() if k in todo})
        saver = Saver(store, todo, reasons)
        done_points = study.n_points - sum(len(study.chunk_indices(k)) for k in todo)
        prog = Progress(study.name, study.n_points, done_points, enabled=progress)
        engine = "serial" if serial else None
        if todo:
            if serial:
                for k in todo:
                    saver.write(run_chunk(study, k, point_fn), engine)
                    prog.update(len(study.chunk_indices(k)))
            else:
                with quiet_client_log():      # a lost scheduler is one line, not the client's traceback
                    engine = _run_distributed(study, saver, todo, prog, workers, scheduler, client, point_fn,
                                             security)
        redone = saver.summary()
        if redone:
            prog.note(f"redone: {redone}")
        if engine is None:
            engine = "none (every chunk was already in the checkpoint)"
        attrs = cube_attributes(study, history, engine)
        attrs["redone"] = redone or "nothing"
        if redone:
            attrs["history"] += f"; redone: {redone}"
        if is_zarr_result(out):
            store.finalize(attrs)
            return out
        _write_cube(study, store, attrs, out)
    except BaseException as exc:
        if store is not None and store.remove_if_empty() and not is_zarr_result(out):
            _remove_empty_parts_dir(out)
        if caused_by_interrupt(exc):
            raise
        fail = as_failure(exc, out)
        if fail is None:
            raise
        saved = study.n_chunks - (len(saver.left) if saver is not None else study.n_chunks)
        raise fail.finish(saved, study.n_chunks) from None
    if not keep_parts:
        store.remove()
        _remove_empty_parts_dir(out)
    return out


def _write_cube(study: Study, store: CheckpointStore, attrs: dict, out: Path) -> None:
    """Assemble the netCDF cube from the store (every chunk checked), with its checksums, and
    write it atomically."""
    from ..io.output import write_netcdf_atomic
    from .checksums import attach_checksums

    data, messages = store.read_all()
    attrs["chunk_engines"] = json.dumps(store.chunk_engines)  # engine -> chunks it computed
    attrs["chunk_redone"] = json.dumps(store.chunk_redone)    # reason -> chunks computed again
    try:
        ds = build_cube(study, data, messages, attrs)
    except ValueError as exc:
        raise SweepError(f"{out}: {exc}") from None
    ds = attach_checksums(ds, study, data, store.chunk_info)
    try:
        write_netcdf_atomic(ds, out)
    except OSError as exc:   # netCDF4 reports a full disk as "NetCDF: HDF error" (errno -101)
        import errno
        import shutil

        if exc.errno in (errno.ENOSPC, errno.EROFS, errno.EACCES, errno.EPERM, errno.EIO, errno.EDQUOT):
            raise
        if shutil.disk_usage(out.parent).free < 2 * ds.nbytes:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(out)) from exc
        raise


def _remove_empty_parts_dir(out: Path) -> None:
    try:
        parts_dir(out).rmdir()
    except OSError:
        pass  # other files (e.g. stores of another study version) stay


def _warn(msg: str) -> None:
    print(f"warning: {msg}", file=sys.stderr, flush=True)


def cube_attributes(study: Study, history: str | None, engine: str) -> dict[str, Any]:
    """Global attributes of the cube: CF, the study, and how it was run (engine, version)."""
    from .. import __version__
    from ..io.output import cf_attributes

    what = history or f"phonation_sweep sweep of study {study.name}"
    return cf_attributes(study.title, f"{what} (engine: {engine}; phonation_sweep {__version__})",
                         study_name=study.name, study_hash=study.spec_hash, study_spec=study.spec_text,
                         study_toml=study.source_text or "", preset=study.preset,
                         family=family_of(study.base),
                         description=study.description, engine=engine, package_version=__version__)


def _run_distributed(study, store, todo, prog, workers, scheduler, client, point_fn, security=None) -> str:
    """Run the chunks ``todo`` on dask, saving each result as it arrives; returns the engine."""
    from distributed import Client

    from .cluster import ClusterError, connect, local_cluster
    from .collect import SubmitWindow, collect_results, window_size

    own_cluster = own_client = None
    try:
        if client is None:
            if scheduler is None:   # every listener on 127.0.0.1, no dashboard
                own_cluster = local_cluster(workers)
                engine = f"local cluster, {workers} worker processes"
                client = own_client = Client(own_cluster, timeout="20s")
            else:                   # one line if unreachable or its TLS certificate does not verify
                engine = f"dask scheduler {scheduler}"
                try:
                    client = own_client = connect(scheduler, security)
                except ClusterError as exc:
                    raise SweepError(str(exc)) from None
        else:
            engine = f"dask scheduler {client.scheduler.address}"
        n_workers = len(client.scheduler_info().get("workers", {}))
        if own_cluster is None:
            engine += f" ({n_workers} workers at start)"
        tag = f"{study.spec_hash}-{os.getpid()}"

        def submit(k):
            return client.submit(run_chunk, study, k, point_fn, retries=3, pure=False,
                                 key=f"sweep-{tag}-{k:06d}")
        # a few chunks per worker thread in flight (each task carries the study, so no worker is
        # favoured for holding it): only the window holds their futures, and once a result is
        # saved the future is released and the scheduler forgets the task
        ac = SubmitWindow(submit, todo, window_size(client))
        collect_results(client, ac, store, engine, prog)   # store: a collect.Saver
        return engine
    finally:
        if own_client is not None:
            own_client.close()
        if own_cluster is not None:
            own_cluster.close()


# -- the cube ----------------------------------------------------------------------------------
def assemble(study: Study, out: str | os.PathLike, history: str | None = None) -> xr.Dataset:
    """The cube of ``study`` built from its checkpoint store (every chunk must be there)."""
    store = CheckpointStore(checkpoint_path(study, out), study, create=False)
    data, messages = store.read_all()
    return build_cube(study, data, messages, cube_attributes(study, history, "unknown"))


def open_cube(path: str | os.PathLike, checked: bool = False) -> xr.Dataset:
    """Open a cube lazily (values are read from the file when used), verified against its
    checksums (:func:`verify.open_verified`: a netCDF cube whole at once, a ``.zarr`` result chunk
    by chunk as it is read; damage stops with one line naming the variable and the chunk;
    ``checked``: the caller has just verified all of it).  Flag variables stay integer codes; see
    :func:`output.decode_cube`."""
    from .verify import open_verified

    return open_verified(path, checked=checked)


def open_cube_attrs(path: str | os.PathLike) -> dict:
    """The global attributes of a cube (netCDF or ``.zarr``), without reading or checking values."""
    if is_zarr_result(path):
        import zarr

        return dict(zarr.open_group(str(path), mode="r").attrs)
    with xr.open_dataset(path, engine="netcdf4") as ds:
        return dict(ds.attrs)
