"""Datasets at the edge: CF global attributes, provenance and atomic netCDF writing."""
from __future__ import annotations

import datetime as _dt
import functools
import json
import os
import subprocess
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterator, Mapping

import xarray as xr

from .. import __version__

REFERENCES = (
    "Sidlof P., Horacek J. (2005) Vocal fold motion and voice production: mathematical modelling and "
    "experiment, Forum Acusticum Budapest; Horacek J., Svec J.G. (2002) J. Fluids Struct. 16:931-955; "
    "Horacek J., Sidlof P., Svec J.G. (2005) J. Fluids Struct. 20:853-869")


class FileFormatError(ValueError):
    """An input file that is missing or is not the netCDF file expected (printed as one line)."""
    user_facing = True


def open_netcdf(path: str | os.PathLike, what: str = "netCDF file", load: bool = False) -> xr.Dataset:
    """Open a netCDF file lazily (or load it into memory), with a clear error if it is missing or
    not netCDF."""
    path = Path(path)
    if not path.is_file():
        raise FileFormatError(f"{path}: no such {what}")
    try:
        return (xr.load_dataset if load else xr.open_dataset)(path, engine="netcdf4")
    except (OSError, ValueError) as exc:
        raise FileFormatError(f"{path}: not a readable {what} ({type(exc).__name__})") from None


@functools.lru_cache(maxsize=1)
def git_commit() -> str:
    """The package checkout's git commit (with '-dirty' if modified), or 'unknown'; asked once per
    process (two git processes: about 10 ms, which every ``simulate`` call paid again)."""
    here = Path(__file__).resolve().parent
    try:
        rev = subprocess.run(["git", "rev-parse", "--short=12", "HEAD"], cwd=here, capture_output=True,
                             text=True, timeout=5)
        if rev.returncode != 0:
            return "unknown"
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=here,
                               capture_output=True, text=True, timeout=5).stdout.strip()
        return rev.stdout.strip() + ("-dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def cf_attributes(title: str, history: str | None = None, **extra: Any) -> dict[str, Any]:
    """CF-1.8 global attributes: Conventions, title, source (package, version, commit), history,
    references, plus ``extra`` (values that are not str/number are stored as JSON)."""
    now = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
    attrs: dict[str, Any] = {
        "Conventions": "CF-1.8",
        "title": title,
        "source": f"phonation_sweep {__version__} (git {git_commit()})",
        "history": f"{now}: {history or 'created by phonation_sweep'}",
        "references": REFERENCES,
    }
    for k, v in extra.items():
        attrs[k] = v if isinstance(v, (str, int, float)) and not isinstance(v, bool) else json.dumps(v, default=str)
    return attrs


@contextmanager
def atomic_path(path: str | os.PathLike, suffix: str = ".partial") -> Iterator[str]:
    """Yield a temporary file name beside ``path``; on success rename it onto ``path``, on any
    error remove it.  ``suffix`` lets writers that infer the format from the name (matplotlib)
    see the right one."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=suffix, dir=path.parent)
    os.close(fd)
    try:
        yield tmp
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)     # mkstemp makes 0600; give the file the usual mode
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_netcdf_atomic(ds: xr.Dataset, path: str | os.PathLike) -> Path:
    """Write ``ds`` with netCDF4 to a temporary file beside ``path`` and rename it into place."""
    with atomic_path(path) as tmp, _without_dask(ds):
        ds.to_netcdf(tmp, engine="netcdf4")
    return Path(path)


@contextmanager
def _without_dask(ds: xr.Dataset) -> Iterator[None]:
    """While ``ds`` holds no dask array and dask.distributed is not imported in this process (so
    no distributed client can be running), xarray's writers are given the answer its check would
    give, dask's threaded scheduler, instead of importing dask.distributed and dask.array to ask
    (about 1 CPU s, more than a short simulation; docs/performance.md, "Start-up").  For an
    unchunked dataset that answer only picks the (threaded) lock: the file is the same.  Otherwise
    xarray asks as usual."""
    import sys

    if "distributed" in sys.modules or ds.chunks:
        yield
        return
    from xarray.backends import locks, writers

    patched = [m for m in (locks, writers) if hasattr(m, "get_dask_scheduler")]
    saved = [m.get_dask_scheduler for m in patched]
    for m in patched:
        m.get_dask_scheduler = _threaded
    try:
        yield
    finally:
        for m, f in zip(patched, saved):
            m.get_dask_scheduler = f


def _threaded(get=None, collection=None) -> str:
    """xarray's ``get_dask_scheduler`` without dask.distributed and dask arrays: threaded."""
    return "threaded"


# A run's file layout.  CF-1.8 (and the IOOS compliance checker) require a dimension named ``time`` to
# be a calendar time coordinate ("<unit> since <date>", which xarray decodes to datetimes); a simulation
# has no date, and its readers want seconds.  So a run file stores its samples along the dimension
# ``sample`` with ``time(sample)`` an auxiliary coordinate in plain seconds from the start of the run
# (a duration, no standard_name): ``xr.open_dataset(run).time`` is float seconds, and ``open_run`` (or
# ``ds.swap_dims(sample="time")``) gives back the in-memory layout of ``simulate`` (dimension ``time``).
RUN_SAMPLE_DIM = "sample"


def run_to_file_layout(ds: xr.Dataset) -> xr.Dataset:
    """A run Dataset (dimension ``time``) in its file layout: dimension ``sample``, ``time(sample)``
    an auxiliary coordinate in s.  Anything without a ``time`` dimension is returned unchanged."""
    if "time" not in ds.dims:
        return ds
    out = ds.drop_indexes("time").rename_dims({"time": RUN_SAMPLE_DIM})
    out["time"].encoding["_FillValue"] = None    # CF: a coordinate has no missing values
    return out


def run_from_file_layout(ds: xr.Dataset) -> xr.Dataset:
    """The in-memory layout (dimension ``time``, indexed) of a run read from a file; files written
    before the ``sample`` layout (dimension ``time`` already) are returned unchanged."""
    if RUN_SAMPLE_DIM in ds.dims and "time" in ds.variables and ds["time"].dims == (RUN_SAMPLE_DIM,):
        return ds.swap_dims({RUN_SAMPLE_DIM: "time"})
    return ds


def write_run_atomic(ds: xr.Dataset, path: str | os.PathLike) -> Path:
    """Write a run Dataset of ``simulate`` atomically in its file layout (see ``run_to_file_layout``)."""
    return write_netcdf_atomic(run_to_file_layout(ds), path)


def open_run(path: str | os.PathLike, load: bool = True) -> xr.Dataset:
    """A run file written by ``write_run_atomic`` (or an older one) in the layout of ``simulate``:
    dimension ``time`` in s from the start of the run (FileFormatError if missing/unreadable)."""
    return run_from_file_layout(open_netcdf(path, "run file", load=load))


def params_attrs(flat: Mapping[str, Any]) -> dict[str, Any]:
    """Parameters as netCDF-safe attributes named ``param_<name>`` (bools as 0/1)."""
    out = {}
    for k, v in flat.items():
        out[f"param_{k}"] = int(v) if isinstance(v, bool) else v
    return out


def decode_flag(da: xr.DataArray) -> xr.DataArray:
    """A CF flag variable (integer codes with ``flag_values`` / ``flag_meanings``) as strings
    (its meanings); any other variable unchanged."""
    import numpy as np

    if da.dtype.kind not in "iu" or "flag_meanings" not in da.attrs:
        return da
    values = np.asarray(da.attrs["flag_values"]).ravel()
    words = np.array(str(da.attrs["flag_meanings"]).split() + [""], dtype=object)
    codes = np.asarray(da.values)
    pos = np.full(codes.shape, len(words) - 1)
    for i, v in enumerate(values):
        pos[codes == v] = i
    attrs = {k: v for k, v in da.attrs.items() if k not in ("flag_values", "flag_meanings")}
    return xr.DataArray(words[pos].astype(str), dims=da.dims, coords=da.coords, attrs=attrs, name=da.name)


def decode_cube(ds: xr.Dataset) -> xr.Dataset:
    """A sweep cube with its integer flag variables (status, kind, criticality, run_status,
    run_state) as strings, and the message table spread back onto the points as ``message``
    (and ``run_message``) strings, "" where there is none; a run ``ok`` whose ``run_validity`` is
    ``out_of_validity`` (a cube older than that run_status word) reads ``out_of_validity``; the per-chunk bookkeeping
    (``chunk_record``: checksums, checked when the cube is opened) is left out.  Loads what it decodes."""
    import numpy as np

    out = ds.drop_vars([v for v in ("chunk_record",) if v in ds])
    for v in list(ds.data_vars):
        if ds[v].dtype.kind in "iu" and "flag_meanings" in ds[v].attrs:
            out[v] = decode_flag(ds[v])
    if "run_status" in out and "run_validity" in out:   # a cube written before run_status had the word
        bad = (out["run_status"] == "ok") & (out["run_validity"] == "out_of_validity")
        out["run_status"] = out["run_status"].where(~bad, "out_of_validity")
    if "message_point" in ds and "status" in ds:
        dims = ds["status"].dims
        shape = ds["status"].shape
        texts = np.asarray(ds["message"].values, dtype=object)
        point = np.asarray(ds["message_point"].values)
        run = np.asarray(ds["message_run"].values)
        mid = np.asarray(ds["message_id"].values)
        out = out.drop_vars(["message", "message_point", "message_run", "message_id"])
        msg = np.full(int(np.prod(shape)), "", dtype=object)
        own = run < 0
        msg[point[own]] = texts[mid[own]]
        out["message"] = (dims, msg.reshape(shape).astype(str), {"long_name": "reason for the status of the point"})
        if "run_status" in ds:
            rdims, rshape = ds["run_status"].dims, ds["run_status"].shape
            rmsg = np.full((int(np.prod(shape)), rshape[-1]), "", dtype=object)
            rmsg[point[~own], run[~own]] = texts[mid[~own]]
            out["run_message"] = (rdims, rmsg.reshape(rshape).astype(str),
                                  {"long_name": "reason for the status of the nonlinear run"})
    return out
