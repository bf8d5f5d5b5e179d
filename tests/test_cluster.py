"""A real external cluster: `dask scheduler` and two `dask worker` processes on 127.0.0.1 whose
working directories (and, where mount namespaces are allowed, whose view of the file system)
do not reach the output folder; one worker is killed mid-sweep."""
from __future__ import annotations

import functools
import json
import os
import shutil
import signal
import subprocess
import sys
import threading
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from phonation_sweep.sweeps.study import parse_study
from phonation_sweep.sweeps.sweep import run_sweep

from cubes import assert_same_cube
from processes import stop, wait_for

HERE = Path(__file__).resolve().parent
DASK = Path(sys.executable).with_name("dask")


def _can_hide(path: Path) -> bool:
    """Whether a process can be started in a mount namespace with ``path`` covered by a tmpfs."""
    if not shutil.which("unshare"):
        return False
    r = subprocess.run(["unshare", "-m", "sh", "-c", f"mount -t tmpfs none {path} && test ! -e {path}/probe"],
                       capture_output=True, timeout=10)
    return r.returncode == 0


@pytest.fixture
def cluster(tmp_path):
    """(scheduler address, {name: worker Popen}, output folder, log file, hidden?)."""
    outdir, logdir = tmp_path / "client_out", tmp_path / "log"
    outdir.mkdir()
    logdir.mkdir()
    (outdir / "probe").write_text("only the client sees this")
    hide = _can_hide(outdir)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(HERE), os.environ.get("PYTHONPATH", "")]),
           "DASK_DISTRIBUTED__WORKER__DAEMON": "False"}
    sched_file = tmp_path / "scheduler.json"
    procs = [subprocess.Popen([str(DASK), "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                               "--scheduler-file", str(sched_file)], env=env, cwd=tmp_path,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    workers = {}
    try:
        wait_for(sched_file.exists, 30, "the scheduler file")
        wait_for(lambda: json.loads(sched_file.read_text() or "{}").get("address"), 30, "the scheduler address")
        address = json.loads(sched_file.read_text())["address"]
        for name in ("wa", "wb"):
            cwd = tmp_path / f"cwd_{name}"
            cwd.mkdir()
            cmd = [str(DASK), "worker", address, "--nthreads", "1", "--no-nanny", "--no-dashboard",
                   "--host", "127.0.0.1", "--name", name, "--local-directory", str(cwd / "dask")]
            if hide:  # the worker sees an empty tmpfs where the client's output folder is
                cmd = ["unshare", "-m", "sh", "-c", f"mount -t tmpfs none {outdir} && exec " + " ".join(cmd)]
            workers[name] = subprocess.Popen(cmd, env=env, cwd=cwd, stdout=subprocess.DEVNULL,
                                             stderr=subprocess.DEVNULL)
            procs.append(workers[name])
        yield address, workers, outdir, logdir / "points.log", hide
    finally:
        stop(procs)


@pytest.mark.slow
def test_worker_killed_mid_sweep_loses_and_repeats_nothing(cluster, tmp_path, monkeypatch):
    from distributed import Client

    address, workers, outdir, log, hidden = cluster
    with Client(address, timeout="30s") as c:
        c.wait_for_workers(2, timeout=60)
        names = {addr: w["name"] for addr, w in c.scheduler_info()["workers"].items()}
        pids = {names[addr]: pid for addr, pid in c.run(os.getpid).items()}
        c.run(__import__, "cluster_points")   # both import the solver now, not one behind the other
    assert set(pids) == {"wa", "wb"}
    study = parse_study({"chunk_size": 3,
                         "axes": {"eta": {"values": [1.5, 2.0, 2.5, 3.0, 4.0], "unit": "1"},
                                  "gap": {"start": 0.15, "stop": 0.5, "num": 8, "unit": "mm"}},
                         "threshold": {"criticality": "none"}}, name="killed")   # 40 points, 14 chunks
    fn = functools.partial(__import__("cluster_points").logged_point, str(log), 0.05)

    # the client saves chunks in this process: record which were saved before the kill
    from phonation_sweep.sweeps.store import CheckpointStore
    saved, saved_lock, saved_at_kill = [], threading.Lock(), set()
    original_write = CheckpointStore.write

    def recording_write(self, res, engine="", *args):
        original_write(self, res, engine, *args)
        with saved_lock:
            saved.append(res.k)

    monkeypatch.setattr(CheckpointStore, "write", recording_write)

    def by_both():   # a third of the points done, some of them by the worker to be killed (a
        # worker still compiling under load can be passed by the other for the whole first third)
        lines = log.read_text().splitlines() if log.exists() else []
        return len(lines) >= study.n_points // 3 and any(int(ln.split()[1]) == pids["wa"] for ln in lines)

    def kill_when_a_third_is_done():
        wait_for(by_both, 60, "points")
        with saved_lock:
            os.kill(pids["wa"], signal.SIGKILL)
            saved_at_kill.update(saved)

    killer = threading.Thread(target=kill_when_a_third_is_done, daemon=True)
    monkeypatch.chdir(outdir)  # the client writes a relative path: only it knows where that is
    killer.start()
    out = run_sweep(study, "cube.nc", scheduler=address, point_fn=fn, progress=False)
    killer.join(timeout=5)
    assert workers["wa"].wait(timeout=10) == -signal.SIGKILL  # it really died mid-sweep

    # every point computed; no saved chunk computed again: only chunks the killed worker had
    # computed (in flight, or finished but not yet gathered by the client: dask then reschedules
    # them) have points computed twice, and only the first time by it
    lines = [tuple(map(int, ln.split())) for ln in log.read_text().splitlines()]
    counts = Counter(flat for flat, _ in lines)
    assert set(counts) == set(range(study.n_points))
    repeated = {flat for flat, n in counts.items() if n > 1}
    assert max(counts.values()) <= 2
    assert saved_at_kill, "no chunk was saved before the kill: the test did not test anything"
    assert not {flat // study.chunk_size for flat in repeated} & saved_at_kill, (sorted(repeated), saved_at_kill)
    by_wa = {flat for flat, pid in lines if pid == pids["wa"]}
    assert by_wa and repeated <= by_wa
    assert {pid for _, pid in lines} == set(pids.values())  # both workers took part

    # workers never touched the output folder (nor wrote beside their own working directories)
    assert sorted(p.name for p in outdir.iterdir()) == ["cube.nc", "probe"]
    for name in workers:
        assert [p.name for p in (tmp_path / f"cwd_{name}").iterdir()] in ([], ["dask"])

    serial = run_sweep(study, tmp_path / "serial.nc", serial=True, progress=False)
    attrs = assert_same_cube(outdir / "cube.nc", serial)
    assert attrs["engine"].startswith(f"dask scheduler {address}")
    print(f"output folder hidden from workers by a mount namespace: {hidden}")
