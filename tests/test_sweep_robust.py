"""Sweeps that survive: zarr resume (Ctrl-C, SIGKILL), verified reads and repair of damaged
chunks (.nc and .zarr), one writer, one-line failures (full disk, read-only output, lost
scheduler), size before work, what was redone, the stale-store note, sharded stores."""
from __future__ import annotations

import errno
import functools
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from phonation_sweep.cli import main
from phonation_sweep.io.output import decode_cube
from phonation_sweep.sweeps.lock import acquire, lock_path, release
from phonation_sweep.sweeps.resume import prepare_output
from phonation_sweep.sweeps.store import CheckpointStore
from phonation_sweep.sweeps.sweep import checkpoint_path, missing_chunks, open_cube, run_sweep
from phonation_sweep.sweeps.verify import CubeDamaged
from sweep_drivers import cheap_point, study as robust_study
from processes import wait_for as _wait_for
from test_cluster import _can_hide

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
ENV = {**os.environ, "PYTHONPATH": os.pathsep.join([str(HERE), str(ROOT), os.environ.get("PYTHONPATH", "")])}
CALLS: list[int] = []


def counting_point(study, values):
    CALLS.append(1)
    return cheap_point(study, values)


def _cube(path) -> xr.Dataset:
    with open_cube(path) as ds:
        return decode_cube(ds.load()).drop_attrs()


def _records(store: Path) -> int:
    d = store / "chunk_record" / "c"
    return len(list(d.iterdir())) if d.is_dir() else 0


def _driver(out: Path, chunk_size=2, delay=0.05) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, str(HERE / "sweep_drivers.py"), str(out), str(chunk_size), str(delay)],
                            env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


@pytest.fixture
def reference(tmp_path):
    out = run_sweep(robust_study(), tmp_path / "reference.zarr", serial=True, point_fn=cheap_point, progress=False)
    return _cube(out)


def _toml(path: Path, n_eta: int = 2) -> Path:
    path.write_text(f'chunk_size = 1\n[axes.eta]\nvalues = {[1.5, 2.0, 3.0][:n_eta]}\nunit = "1"\n'
                    '[axes.gap]\nvalues = [0.2, 0.3]\nunit = "mm"\n[threshold]\ncriticality = "none"\n')
    return path


# -- 1. one resume rule ---------------------------------------------------------------------------
def test_zarr_resume_after_ctrl_c_equals_uninterrupted(tmp_path, reference):
    calls = []

    def interrupted(study, values):
        if len(calls) == 7:
            raise KeyboardInterrupt
        calls.append(1)
        return cheap_point(study, values)

    out = tmp_path / "c.zarr"
    study = robust_study()
    with pytest.raises(KeyboardInterrupt):
        run_sweep(study, out, serial=True, point_fn=interrupted, progress=False)
    assert missing_chunks(study, out) == list(range(3, study.n_chunks))   # 3 chunks saved, the 4th lost
    assert not lock_path(out).exists()
    assert prepare_output(study, out) .up_to_date is False                # an unfinished store: resume
    run_sweep(study, out, serial=True, point_fn=cheap_point, progress=False)
    xr.testing.assert_identical(_cube(out), reference)
    assert prepare_output(study, out).up_to_date                          # finished and intact


@pytest.mark.slow
def test_zarr_resume_after_sigkill_takes_over_the_lock(tmp_path, reference, capsys):
    out = tmp_path / "k.zarr"
    proc = _driver(out, delay=0.1)
    try:
        _wait_for(lambda: _records(out) >= 3 or proc.poll() is not None, 120, "three saved chunks")
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL, proc.stderr.read()
    assert lock_path(out).exists()                                        # SIGKILL leaves its lock
    study = robust_study()
    todo = missing_chunks(study, out)
    assert 0 < len(todo) < study.n_chunks
    run_sweep(study, out, serial=True, point_fn=cheap_point, progress=False)
    err = capsys.readouterr().err
    assert f"note: took over the lock {lock_path(out)}" in err and f"pid {proc.pid}" in err
    xr.testing.assert_identical(_cube(out), reference)
    assert not lock_path(out).exists()


def test_cli_rerun_of_a_finished_zarr_is_up_to_date(tmp_path, capsys):
    toml, out = _toml(tmp_path / "two.toml"), tmp_path / "two.zarr"
    assert main(["sweep", str(toml), "--out", str(out), "--serial", "--quiet"]) == 0
    capsys.readouterr()
    assert main(["sweep", str(toml), "--out", str(out), "--serial", "--quiet"]) == 0
    assert "up to date" in capsys.readouterr().out


# -- 2. verified reads, repair --------------------------------------------------------------------
def _damage(out: Path, study) -> None:
    """Chunk 2 of U0_crit silently wrong: chunk 1's values written over it behind the cube's back
    (through zarr into the shard, or through netCDF4)."""
    if out.suffix == ".zarr":
        import zarr

        a = zarr.open_array(str(out / "U0_crit"), mode="r+")
        a[4:6] = a[2:4]
        return
    import netCDF4

    with netCDF4.Dataset(out, "r+") as d:
        a = d["U0_crit"][:]
        flat = a.reshape(-1)
        flat[study.chunk_indices(2).start] *= 1.01
        d["U0_crit"][:] = flat.reshape(a.shape)


@pytest.mark.parametrize("fmt", ["nc", "zarr"])
def test_damaged_chunk_is_caught_by_every_reader_and_repaired(tmp_path, fmt, reference, capsys):
    from phonation_sweep.figures.line_plots import write_line
    from phonation_sweep.figures.maps import write_map
    from phonation_sweep.sweeps.export import export_csv

    study = robust_study()
    out = run_sweep(study, tmp_path / f"c.{fmt}", serial=True, point_fn=cheap_point, progress=False)
    _damage(out, study)
    named = "variable U0_crit, chunk 2 (points 4-5)"
    for read in (lambda: open_cube(out).load(), lambda: export_csv(out, tmp_path / "x.csv"),
                 lambda: write_map(out, "eta", "gap", "U0_crit"), lambda: write_line(out, "eta", "U0_crit")):
        with pytest.raises(CubeDamaged, match=named.replace("(", r"\(").replace(")", r"\)")):
            read()
    capsys.readouterr()
    assert main(["verify", str(out)]) == 1
    cap = capsys.readouterr()
    assert named in cap.out and "rerun" in cap.err
    assert main(["export", str(out), "--csv", str(tmp_path / "y.csv")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and named in err[0]
    assert not (tmp_path / "x.csv").exists() and not (tmp_path / "y.csv").exists()

    CALLS.clear()
    plan = prepare_output(study, out)
    assert not plan.up_to_date and plan.redo == {2: "damaged in the cube"}
    run_sweep(study, out, serial=True, point_fn=counting_point, progress=False, redo=plan.redo)
    assert len(CALLS) == len(study.chunk_indices(2))                      # exactly the damaged chunk
    xr.testing.assert_identical(_cube(out), reference)
    assert main(["verify", str(out)]) == 0
    with open_cube(out) as ds:
        assert ds.attrs["redone"] == "1 chunk recomputed (1 damaged in the cube)"
        assert "redone: 1 chunk recomputed" in ds.attrs["history"]


# -- 3. one writer --------------------------------------------------------------------------------
@pytest.mark.slow
def test_second_sweep_on_the_same_output_refuses_at_once(tmp_path, reference, capsys):
    out = tmp_path / "c.zarr"
    proc = _driver(out, delay=0.1)
    try:
        _wait_for(lambda: lock_path(out).exists() or proc.poll() is not None, 60, "the first sweep's lock")
        assert main(["sweep", str(_toml(tmp_path / "s.toml")), "--out", str(out), "--serial", "--quiet"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "is being written by another sweep" in err[0] and f"pid {proc.pid}" in err[0]
        assert proc.wait(timeout=120) == 0, proc.stderr.read()
    finally:
        if proc.poll() is None:
            proc.kill()
    xr.testing.assert_identical(_cube(out), reference)
    assert not lock_path(out).exists()


def test_lock_of_a_process_that_is_gone_is_taken_over(tmp_path):
    out = tmp_path / "c.nc"
    gone = subprocess.Popen([sys.executable, "-c", "pass"])
    gone.wait()
    lock_path(out).write_text(json.dumps({"host": os.uname().nodename, "pid": gone.pid, "pid_start": 1.0,
                                          "started": "earlier", "command": "an old sweep"}))
    notes = []
    acquire(out, "test", note=notes.append)
    try:
        assert len(notes) == 1 and "took over the lock" in notes[0] and "an old sweep" in notes[0]
        assert json.loads(lock_path(out).read_text())["pid"] == os.getpid()
    finally:
        release(out)
    assert not lock_path(out).exists()


# -- 4. every failure one line, resumable ---------------------------------------------------------
@pytest.mark.parametrize("code, words", [(errno.ENOSPC, "disk full while writing"),
                                         (errno.EROFS, "cannot write")])
@pytest.mark.parametrize("after", [0, 2])
def test_full_disk_or_read_only_output_is_one_line_and_resumes(tmp_path, monkeypatch, capsys, code, words, after):
    toml, out = _toml(tmp_path / "s.toml"), tmp_path / "c.nc"
    written = []
    original = CheckpointStore.write

    def failing_write(self, res, *args):
        if len(written) == after:
            raise OSError(code, os.strerror(code), str(self.path / "U0_crit" / "c" / str(res.k)))
        written.append(res.k)
        return original(self, res, *args)

    monkeypatch.setattr(CheckpointStore, "write", failing_write)
    assert main(["sweep", str(toml), "--out", str(out), "--serial", "--quiet"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"error: {words}") and "rerun the same command to resume" in err[0]
    assert ("nothing is saved" if after == 0 else f"{after} of 4 chunks are saved") in err[0]
    assert not out.exists() and not lock_path(out).exists()
    if after == 0:       # nothing computed: nothing left behind
        assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]
    monkeypatch.setattr(CheckpointStore, "write", original)
    assert main(["sweep", str(toml), "--out", str(out), "--serial"]) == 0
    assert (f"resuming, {after} of 4 points" in capsys.readouterr().err) == (after > 0)
    ref = tmp_path / "ref.nc"
    assert main(["sweep", str(toml), "--out", str(ref), "--serial", "--quiet"]) == 0
    xr.testing.assert_identical(_cube(out), _cube(ref))


@pytest.fixture
def scheduler(tmp_path):
    """An external `dask scheduler` and one worker on 127.0.0.1: (address, scheduler Popen)."""
    dask = Path(sys.executable).with_name("dask")
    sched_file = tmp_path / "scheduler.json"
    sched = subprocess.Popen([str(dask), "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                              "--scheduler-file", str(sched_file)], env=ENV, cwd=tmp_path,
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    procs = [sched]
    try:
        _wait_for(lambda: sched_file.exists() and json.loads(sched_file.read_text() or "{}").get("address"),
                  60, "the scheduler")
        address = json.loads(sched_file.read_text())["address"]
        procs.append(subprocess.Popen([str(dask), "worker", address, "--nthreads", "1", "--no-dashboard",
                                       "--local-directory", str(tmp_path / "w")], env=ENV, cwd=tmp_path,
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        yield address, sched
    finally:
        for p in procs[::-1]:
            if p.poll() is None:
                p.kill()
            p.wait(timeout=30)


@pytest.mark.slow
def test_lost_scheduler_is_one_line_and_resumes(tmp_path, scheduler, reference):
    import threading

    from phonation_sweep.sweeps.faults import SweepFailed

    address, sched = scheduler
    out, study = tmp_path / "c.zarr", robust_study()
    killer = threading.Thread(target=lambda: (_wait_for(lambda: _records(out) >= 3, 120, "saved chunks"),
                                              sched.kill()), daemon=True)
    killer.start()
    with pytest.raises(SweepFailed) as info:
        run_sweep(study, out, scheduler=address, point_fn=functools.partial(cheap_point, delay=0.1),
                  progress=False)
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith("lost the dask scheduler") and "chunks are saved" in msg, msg
    assert info.value.exit_code == 1 and not lock_path(out).exists()
    saved = study.n_chunks - len(missing_chunks(study, out))
    assert saved >= 3
    CALLS.clear()
    run_sweep(study, out, serial=True, point_fn=counting_point, progress=False)
    assert len(CALLS) == study.n_points - saved * study.chunk_size
    xr.testing.assert_identical(_cube(out), reference)


# -- 5. size before work --------------------------------------------------------------------------
def test_billion_point_study_is_refused_before_anything_is_created(tmp_path, capsys):
    toml = tmp_path / "huge.toml"
    toml.write_text('[axes.eta]\nstart = 1.2\nstop = 4.0\nnum = 31623\nunit = "1"\n'
                    '[axes.gap]\nstart = 0.1\nstop = 0.6\nnum = 31623\nunit = "mm"\n[threshold]\n')
    for out in ("huge.nc", "huge.zarr"):
        assert main(["sweep", str(toml), "--out", str(tmp_path / out)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "1,000,014,129 points" in err[0] and "--allow-large" in err[0], err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["huge.toml"]


def test_size_line_comes_first(tmp_path, capsys):
    run_sweep(robust_study(), tmp_path / "c.zarr", serial=True, point_fn=cheap_point)
    first = capsys.readouterr().err.splitlines()[0]
    assert first.startswith("[sweep robust] 24 points in 12 chunks of 2; expected store about "), first


# -- 6. what was redone ---------------------------------------------------------------------------
class _FakeFuture:
    def __init__(self, res, key):
        self.res, self.key = res, key

    def result(self, timeout=None):
        return self.res

    def release(self):
        pass

    def cancelled(self):
        return False


class _FakeAsCompleted:
    """Hands out its batches when the fake clock reaches their time."""

    def __init__(self, batches, clock):
        self.batches, self.clock = list(batches), clock

    def is_empty(self):
        return not self.batches

    def has_ready(self):
        return bool(self.batches) and self.clock() >= self.batches[0][0]

    def next_batch(self, block=False):
        return self.batches.pop(0)[1]


class _FakeClient:
    status = "running"

    def scheduler_info(self):
        return {"workers": {"a": {}}}

    def run_on_scheduler(self, fn, keys):
        return []


def test_stall_and_duplicates_are_reported(tmp_path, monkeypatch):
    from phonation_sweep.sweeps import collect
    from phonation_sweep.sweeps.collect import Saver, collect_results
    from phonation_sweep.sweeps.sweep import Progress, run_chunk

    study = robust_study(chunk_size=8)        # 3 chunks
    results = [run_chunk(study, k, cheap_point) for k in range(3)]
    for r in results:
        r.seconds = 0.5
    now = [0.0]
    clock = lambda: now[0]                            # noqa: E731
    monkeypatch.setattr(collect.time, "sleep", lambda s: now.__setitem__(0, now[0] + 1.0))
    ac = _FakeAsCompleted([(0, [_FakeFuture(results[0], "a"), _FakeFuture(results[1], "b")]),
                           (0, [_FakeFuture(results[0], "a2")]),            # chunk 0 again: a duplicate
                           (30, [_FakeFuture(results[2], "c")])], clock)    # 30 s of silence first
    lines = []
    prog = Progress("robust", study.n_points, interval=3.0, clock=clock)
    prog._print = lines.append
    store = CheckpointStore(tmp_path / "s.zarr", study)
    saver = Saver(store, range(3))
    collect_results(_FakeClient(), ac, saver, "fake", prog, clock=clock)
    waits = [ln for ln in lines if "waiting on 1 chunk for" in ln]
    assert waits and waits[0].startswith("16/24 points; waiting on 1 chunk for 1")   # after 5 x 0.5 s < 10 s
    assert saver.duplicates == 1 and saver.summary() == "1 duplicate result dropped"
    assert store.verify() == []


# -- 9. the stale-store note ----------------------------------------------------------------------
def test_stale_store_note_gives_the_true_size_and_a_command_that_works(tmp_path):
    from phonation_sweep.sweeps.sweep_summary import disk_bytes, stale_checkpoints, stale_note

    out = tmp_path / "c.nc"
    old = robust_study(chunk_size=3)
    run_sweep(old, out, serial=True, point_fn=cheap_point, progress=False, keep_parts=True)
    new = robust_study(chunk_size=4)
    stale = stale_checkpoints(new, out)
    assert stale == [checkpoint_path(old, out)]
    size = disk_bytes(stale[0])
    assert size > 5_000          # the old note said "0 kB" (it counted files only)
    note = stale_note(new, out)
    assert f"({size / 1e3:.3g} kB)" in note or f"({size / 1e6:.3g} MB)" in note, note
    cmd = note.split("remove them with ", 1)[1]
    subprocess.run(cmd, shell=True, check=True)
    assert not stale[0].exists() and stale_note(new, out) is None


# -- issue 18: a rerun whose study changed keeps the old cube -------------------------------------
def test_changed_study_keeps_the_old_cube_as_a_backup(tmp_path, capsys):
    toml, out = _toml(tmp_path / "s.toml", 2), tmp_path / "c.nc"
    assert main(["sweep", str(toml), "--out", str(out), "--serial", "--quiet"]) == 0
    with xr.open_dataset(out) as ds:
        old_hash = ds.attrs["study_hash"]
    _toml(toml, 3)
    capsys.readouterr()
    assert main(["sweep", str(toml), "--out", str(out), "--serial", "--quiet"]) == 0
    err = capsys.readouterr().err
    bak = tmp_path / f"c.{old_hash[:12]}.nc"
    assert f"note: {out} is the cube of another version of this study (spec {old_hash}, 4 points" in err
    assert f"kept as {bak}" in err
    with xr.open_dataset(bak) as a, xr.open_dataset(out) as b:
        assert a.attrs["study_hash"] == old_hash and a["status"].size == 4 and b["status"].size == 6


# -- 7. fewer files -------------------------------------------------------------------------------
@pytest.mark.slow
def test_file_count_of_a_20000_point_store(tmp_path):
    """2 x 10^4 points in 200 chunks: one file per array (shard) plus metadata, not ~8 per chunk;
    the result still reads, verifies and repairs per chunk."""
    from phonation_sweep.sweeps.study import parse_study
    from phonation_sweep.sweeps.verify import verify_cube

    study = parse_study({"title": "files", "chunk_size": 100,
                         "axes": {"eta": {"start": 1.2, "stop": 4.0, "num": 200, "unit": "1"},
                                  "gap": {"start": 0.1, "stop": 0.6, "num": 100, "unit": "mm"}},
                         "threshold": {"criticality": "none"}}, name="files")
    out = run_sweep(study, tmp_path / "f.zarr", serial=True, point_fn=cheap_point, progress=False)
    files = [p for p in out.rglob("*") if p.is_file()]
    arrays = [p for p in files if p.name == "zarr.json" and p.parent != out]
    assert len(arrays) == 14          # 6 variables, flat_index, chunk_record, 4 message arrays, 2 axes
    assert len(files) <= 1 + 2 * len(arrays), sorted(str(p.relative_to(out)) for p in files)  # empty tables: no data file
    for v in ("U0_crit", "f_crit", "P_sub_crit", "status", "kind", "criticality", "flat_index", "chunk_record"):
        assert [p.name for p in (out / v / "c").rglob("*") if p.is_file()] == ["0"], v   # one shard
    assert main(["verify", str(out)]) == 0
    import zarr

    a = zarr.open_array(str(out / "f_crit"), mode="r+")
    a[10_050] = 1.0                   # one value of chunk 100, inside the shard
    assert [d.chunk for d in verify_cube(out)] == [100]
    plan = prepare_output(study, out, note=lambda m: None)
    CALLS.clear()
    run_sweep(study, out, serial=True, point_fn=counting_point, progress=False, redo=plan.redo)
    assert len(CALLS) == 100 and main(["verify", str(out)]) == 0
    assert len([p for p in out.rglob("*") if p.is_file()]) == len(files)


@pytest.mark.slow
@pytest.mark.parametrize("out_name", ["c.zarr", "c.nc"])
def test_a_really_full_disk_is_one_line_and_resumes(tmp_path, out_name):
    """A 120 kB tmpfs (in a mount namespace) fills after two chunks; the rerun, with space freed
    (the tmpfs grown), resumes; the result equals a run on a roomy disk."""
    mnt = tmp_path / "mnt"
    mnt.mkdir()
    if not _can_hide(mnt):              # a tmpfs can be mounted over it
        pytest.skip("no mount namespaces here")
    toml = _toml(tmp_path / "s.toml", 3)
    sweep = f"{sys.executable} -m phonation_sweep sweep {toml} --out {mnt / out_name} --serial"
    script = (f"mount -t tmpfs -o size=120k none {mnt} && {sweep} --quiet 2> {tmp_path}/err1; echo $? > {tmp_path}/rc1; "
              f"ls -A {mnt} > {tmp_path}/left; mount -o remount,size=20m {mnt} && {sweep} 2> {tmp_path}/err2; "
              f"echo $? > {tmp_path}/rc2; cp -r {mnt / out_name} {tmp_path}/saved_{out_name}")
    subprocess.run(["unshare", "-m", "sh", "-c", script], env=ENV, cwd=tmp_path, timeout=600, check=True)
    err1 = (tmp_path / "err1").read_text().strip().splitlines()
    assert (tmp_path / "rc1").read_text().strip() == "1"
    assert len(err1) == 1 and err1[0].startswith("error: disk full while writing") and "resume" in err1[0], err1
    assert (tmp_path / "rc2").read_text().strip() == "0", (tmp_path / "err2").read_text()
    if "nothing is saved" not in err1[0]:
        assert "resuming, " in (tmp_path / "err2").read_text()
    ref = tmp_path / f"ref_{out_name}"
    assert main(["sweep", str(toml), "--out", str(ref), "--serial", "--quiet"]) == 0
    xr.testing.assert_identical(_cube(tmp_path / f"saved_{out_name}"), _cube(ref))


def test_no_worker_for_a_minute_ends_the_run_in_one_line(tmp_path, monkeypatch):
    from phonation_sweep.sweeps import collect
    from phonation_sweep.sweeps.collect import Saver, collect_results
    from phonation_sweep.sweeps.faults import SweepFailed
    from phonation_sweep.sweeps.sweep import Progress

    class NoWorkers(_FakeClient):
        def scheduler_info(self):
            return {"workers": {}}

    study = robust_study(chunk_size=8)
    now = [0.0]
    monkeypatch.setattr(collect.time, "sleep", lambda s: now.__setitem__(0, now[0] + 1.0))
    ac = _FakeAsCompleted([(1e9, [])], lambda: now[0])        # never ready
    saver = Saver(CheckpointStore(tmp_path / "s.zarr", study), range(3))
    with pytest.raises(SweepFailed) as info:
        collect_results(NoWorkers(), ac, saver, "fake", Progress("robust", 24, enabled=False, clock=lambda: now[0]),
                        clock=lambda: now[0])
    assert 60 <= now[0] <= 63
    line = str(info.value.finish(0, 3))
    assert line.startswith("no dask worker for 6") and "(all workers lost): nothing is saved; start workers" in line


def test_cube_of_the_older_format_is_read_with_a_warning_and_kept_on_rerun(tmp_path, capsys):
    """A cube without checksums (format 1): readers warn in one line, verify exits 1, and a rerun
    keeps it as a backup instead of replacing it silently."""
    from phonation_sweep.io.output import write_netcdf_atomic

    toml, out = _toml(tmp_path / "s.toml", 2), tmp_path / "c.nc"
    assert main(["sweep", str(toml), "--out", str(out), "--serial", "--quiet"]) == 0
    with xr.load_dataset(out) as ds:
        old = ds.drop_vars("chunk_record")
    for a in ("cube_format", "chunk_size", "table_checksums"):
        old.attrs.pop(a)
    write_netcdf_atomic(old, out)
    capsys.readouterr()
    with open_cube(out) as ds:
        assert int(ds["status"].size) == 4
    assert capsys.readouterr().err.count("no checksums (cube format 1") == 1
    assert main(["verify", str(out)]) == 1
    capsys.readouterr()
    assert main(["sweep", str(toml), "--out", str(out), "--serial", "--quiet"]) == 0
    bak = tmp_path / "c.format1.nc"
    assert f"note: {out} is in cube format 1 (no checksums; now format 2): kept as {bak}" in capsys.readouterr().err
    assert bak.exists() and main(["verify", str(out)]) == 0


@pytest.mark.slow
def test_lost_scheduler_prints_one_line_from_the_command_line(tmp_path, scheduler, capfd):
    """The command line, the real solver, an external scheduler killed mid-run: one line on stderr
    besides progress (no client log, no traceback), exit 1; the rerun resumes and finishes."""
    import threading

    address, sched = scheduler
    toml, out = tmp_path / "s.toml", tmp_path / "c.zarr"
    toml.write_text('chunk_size = 5\n[axes.eta]\nstart = 1.2\nstop = 4.0\nnum = 20\nunit = "1"\n'
                    '[axes.gap]\nstart = 0.1\nstop = 0.6\nnum = 20\nunit = "mm"\n[threshold]\ncriticality = "none"\n')
    killer = threading.Thread(target=lambda: (_wait_for(lambda: _records(out) >= 3, 300, "saved chunks"),
                                              sched.kill()), daemon=True)
    killer.start()
    assert main(["sweep", str(toml), "--out", str(out), "--scheduler", address]) == 1
    err = [ln for ln in capfd.readouterr().err.splitlines() if ln.strip() and not ln.startswith("[sweep ")]
    assert len(err) == 1 and err[0].startswith("error: lost the dask scheduler") and "to resume" in err[0], err
    assert main(["sweep", str(toml), "--out", str(out), "--serial", "--quiet"]) == 0
    assert main(["verify", str(out)]) == 0
    assert "400 points (" in capfd.readouterr().out


@pytest.mark.slow
def test_a_stopped_worker_is_reported_while_the_sweep_waits(tmp_path, capsys):
    """SIGSTOP one of two local workers mid-sweep for 30 s (the other finishes the rest in about
    6 s, so the sweep then waits on the stopped one for well over the 10 s a stall needs): the
    progress says what it waits on; after SIGCONT the sweep finishes and equals the reference."""
    import threading

    import distributed

    out, study = tmp_path / "c.zarr", robust_study()
    from phonation_sweep.sweeps.cluster import local_cluster

    with local_cluster(2) as cluster, distributed.Client(cluster) as client:
        pid = list(client.run(os.getpid).values())[0]

        def stop_for_a_while():
            _wait_for(lambda: _records(out) >= 3, 120, "saved chunks")
            os.kill(pid, signal.SIGSTOP)
            time.sleep(30)
            os.kill(pid, signal.SIGCONT)
        threading.Thread(target=stop_for_a_while, daemon=True).start()
        run_sweep(study, out, client=client, point_fn=functools.partial(cheap_point, delay=0.3))
    err = capsys.readouterr().err
    assert "; waiting on " in err and "a worker may be stopped or overloaded" in err, err
    ref = run_sweep(study, tmp_path / "ref.zarr", serial=True, point_fn=cheap_point, progress=False)
    xr.testing.assert_identical(_cube(out), _cube(ref))
