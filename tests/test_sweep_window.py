"""A distributed sweep submits its chunks through a bounded window (collect.SubmitWindow): the
client holds a few tasks per worker thread, never one per chunk, and every chunk still runs once."""
from __future__ import annotations

import logging

import pytest
import xarray as xr

from phonation_sweep.io.output import decode_cube
from phonation_sweep.sweeps import collect
from phonation_sweep.sweeps.collect import SubmitWindow, window_size
from phonation_sweep.sweeps.sweep import open_cube, run_sweep
from sweep_drivers import cheap_point, study as small_study


class _Fut:
    def __init__(self, k):
        self.k = k


class _FakeAC:
    """as_completed whose futures finish ``per_batch`` at a time, oldest first."""

    def __init__(self, per_batch):
        self.held, self.per_batch, self.most = [], per_batch, 0

    def add(self, fut):
        self.held.append(fut)
        self.most = max(self.most, len(self.held))

    def count(self):
        return len(self.held)

    def is_empty(self):
        return not self.held

    def has_ready(self):
        return bool(self.held)

    def next_batch(self, block=False):
        out, self.held = self.held[:self.per_batch], self.held[self.per_batch:]
        return out


@pytest.mark.parametrize("per_batch", [1, 3, 10])
def test_window_holds_at_most_its_size_and_submits_every_chunk_once_in_order(per_batch):
    submitted, taken = [], []
    ac = _FakeAC(per_batch)
    win = SubmitWindow(lambda k: submitted.append(k) or _Fut(k), range(100), lambda: 7, ac=ac)
    assert submitted == list(range(7))            # filled at once, not one chunk per result
    while not win.is_empty():
        taken += [f.k for f in win.next_batch()]
        assert ac.count() <= 7
    assert ac.most == 7 and submitted == taken == list(range(100))


def test_window_of_an_empty_todo_is_empty():
    win = SubmitWindow(lambda k: pytest.fail("nothing to submit"), [], lambda: 4, ac=_FakeAC(1))
    assert win.is_empty() and win.next_batch() == []


def test_window_size_follows_the_worker_threads_and_keeps_the_last_on_error():
    class Client:
        threads, fail = [1, 1], False

        def scheduler_info(self):
            if self.fail:
                raise OSError("scheduler gone")
            return {"workers": {f"w{i}": {"nthreads": n} for i, n in enumerate(self.threads)}}

    now, c = [0.0], Client()
    size = window_size(c, every=5.0, clock=lambda: now[0])
    assert size() == collect.MIN_WINDOW                       # 2 threads: 8 < the minimum
    c.threads = [4] * 8
    assert size() == collect.MIN_WINDOW                       # asked again only after 5 s
    now[0] = 6.0
    assert size() == collect.WINDOW_PER_THREAD * 32
    c.fail, now[0] = True, 12.0
    assert size() == collect.WINDOW_PER_THREAD * 32


def test_distributed_sweep_through_a_narrow_window_equals_serial(tmp_path, monkeypatch):
    """12 chunks through a window of 2 on a 2-worker cluster: the same cube as --serial.

    The window is the client's (collect.SubmitWindow), so the cluster's workers are threads
    (processes=False): worker processes would add about 5 s of CPU (their start-up and imports) for
    the same check; a sweep on process workers equal to --serial is tests/test_sweep.py's
    (its module `client`)."""
    distributed = pytest.importorskip("distributed")
    monkeypatch.setattr(collect, "MIN_WINDOW", 2)
    monkeypatch.setattr(collect, "WINDOW_PER_THREAD", 1)
    most = []
    fill = SubmitWindow.fill

    def watched(self):
        fill(self)
        most.append(self.ac.count())
    monkeypatch.setattr(SubmitWindow, "fill", watched)
    study = small_study()
    ref = run_sweep(study, tmp_path / "serial.zarr", serial=True, point_fn=cheap_point, progress=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None,
                                  scheduler_kwargs={"dashboard": False, "dashboard_address": "127.0.0.1:0"},
                                  silence_logs=logging.ERROR) as cluster, distributed.Client(cluster) as client:
        out = run_sweep(study, tmp_path / "dist.zarr", client=client, point_fn=cheap_point, progress=False)
        assert not [k for k in client.futures if str(k).startswith("sweep-")]   # nothing left held
    assert study.n_chunks == 12 and len(most) >= 6 and max(most) <= 2
    with open_cube(ref) as a, open_cube(out) as b:
        xr.testing.assert_identical(decode_cube(a.load()).drop_attrs(), decode_cube(b.load()).drop_attrs())
