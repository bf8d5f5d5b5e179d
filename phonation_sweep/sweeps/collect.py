"""Taking a distributed sweep's results as they come, and saying what went wrong or was redone.

:func:`collect_results` polls the ``as_completed`` iterator instead of blocking on it, so that
between results it can watch the run:

* a result for a chunk already saved (a task that ran twice) is dropped and counted;
* a chunk whose task the scheduler marks *suspicious* (it was running on a worker that died and
  was started again elsewhere) is saved with ``redone = "lost with a worker"``;
* when no chunk has finished for several times the median chunk time, the progress line says
  ``waiting on 3 chunks for 27 s`` (a stopped or overloaded worker);
* the chunks are submitted through a :class:`SubmitWindow`, a few per worker thread at a time, so
  that the client (and a local cluster's scheduler, which runs in the same process) holds a
  bounded number of tasks however many chunks the study has: its memory does not grow with the grid;
* no worker for :data:`NO_WORKER_WAIT` s, a lost scheduler (cancelled futures, closed comms) and
  a task that killed its workers end the run with :class:`phonation_sweep.sweeps.faults.SweepFailed`
  (one line, exit code 1); every chunk saved before stays.
"""
from __future__ import annotations

import math
import statistics
import time
from contextlib import contextmanager
from typing import Callable, Iterator

from .faults import SweepFailed

#: seconds without any worker before the run gives up
NO_WORKER_WAIT = 60.0
#: a stall is reported after this many median chunk times (and at least STALL_MIN s)
STALL_FACTOR, STALL_MIN = 5.0, 10.0
#: chunks in flight per worker thread, and at least this many (:class:`SubmitWindow`)
WINDOW_PER_THREAD, MIN_WINDOW = 4, 16


class SubmitWindow:
    """An ``as_completed`` fed a bounded number of chunks: whenever fewer than ``size()`` of its
    futures are running or waiting to be taken, ``submit(k)`` is called for the next chunk ``k`` of
    ``todo``.  It has the three methods :func:`collect_results` uses (``is_empty``, ``has_ready``,
    ``next_batch``); a taken batch makes room for as many new chunks at once, so the workers keep
    busy while the client saves."""

    def __init__(self, submit: Callable[[int], object], todo, size: Callable[[], int], ac=None):
        if ac is None:
            from distributed import as_completed

            ac = as_completed()
        self.submit, self.todo, self.size, self.ac = submit, iter(todo), size, ac
        self.exhausted = False
        self.fill()

    def fill(self) -> None:
        want = self.size()
        while not self.exhausted and self.ac.count() < want:
            k = next(self.todo, None)
            if k is None:
                self.exhausted = True
            else:
                self.ac.add(self.submit(k))

    def is_empty(self) -> bool:
        return self.exhausted and self.ac.is_empty()

    def has_ready(self) -> bool:
        return self.ac.has_ready()

    def next_batch(self, block: bool = False) -> list:
        batch = self.ac.next_batch(block=block)
        self.fill()
        return batch


def window_size(client, every: float = 5.0, clock: Callable[[], float] = time.monotonic) -> Callable[[], int]:
    """``size()`` for :class:`SubmitWindow`: :data:`WINDOW_PER_THREAD` chunks per worker thread of
    the cluster (at least :data:`MIN_WINDOW`), asked of the scheduler at most every ``every`` s (a
    cluster that grows gets a wider window; an unanswered question keeps the last size)."""
    last = {"t": -math.inf, "n": MIN_WINDOW}

    def size() -> int:
        now = clock()
        if now - last["t"] >= every:
            last["t"] = now
            try:
                threads = sum(w.get("nthreads", 1) for w in client.scheduler_info().get("workers", {}).values())
            except Exception:
                return last["n"]
            last["n"] = max(MIN_WINDOW, WINDOW_PER_THREAD * threads)
        return last["n"]
    return size


class Saver:
    """Saves each chunk once in ``store`` with why it was computed again; counts duplicates."""

    def __init__(self, store, todo, reasons: dict[int, str] | None = None):
        self.store, self.left, self.reasons = store, set(todo), dict(reasons or {})
        self.duplicates = self.saved = 0
        self.redone: dict[str, int] = {}

    def write(self, res, engine: str, lost: bool = False) -> bool:
        """Save ``res`` unless its chunk is already saved (then count it); True if saved."""
        if res.k not in self.left:
            self.duplicates += 1
            return False
        why = self.reasons.get(res.k) or ("lost with a worker" if lost else "")
        self.store.write(res, engine, why)
        if why:
            self.redone[why] = self.redone.get(why, 0) + 1
        self.left.discard(res.k)
        self.saved += 1
        return True

    def summary(self) -> str:
        """``2 chunks recomputed (1 damaged, 1 lost with a worker), 1 duplicate dropped`` or ""."""
        parts = []
        n = sum(self.redone.values())
        if n:
            parts.append(f"{n} chunk{'s' * (n != 1)} recomputed ("
                         + ", ".join(f"{c} {w}" for w, c in sorted(self.redone.items())) + ")")
        if self.duplicates:
            parts.append(f"{self.duplicates} duplicate result{'s' * (self.duplicates != 1)} dropped")
        return ", ".join(parts)


def _suspicious_keys(client, keys: list) -> set:
    """Keys among ``keys`` that the scheduler reran after losing a worker (empty if unknown)."""
    def probe(dask_scheduler, keys):     # runs on the scheduler (pickled by value)
        out = []
        for key in keys:
            ts = dask_scheduler.tasks.get(key)
            if ts is not None and getattr(ts, "suspicious", 0) > 0:
                out.append(key)
        return out
    try:
        return set(client.run_on_scheduler(probe, keys=keys))
    except Exception:
        return set()


def _worker_count(client) -> int | None:
    try:
        return len(client.scheduler_info().get("workers", {}))
    except Exception:
        return None


def collect_results(client, ac, saver: Saver, engine: str, prog, *, poll: float = 0.05,
                    clock: Callable[[], float] = time.monotonic, no_worker_wait: float = NO_WORKER_WAIT) -> None:
    """Save every result of ``ac`` (a ``distributed.as_completed``) through ``saver``, watching
    for stalls, lost workers and a lost scheduler (see the module docstring)."""
    _collect(client, ac, saver, engine, prog, poll, clock, no_worker_wait)


@contextmanager
def quiet_client_log() -> Iterator[None]:
    """Silence the dask client's own log (``Failed to reconnect to scheduler ...`` and the
    traceback of its reconnect loop when the client is closed): what it reports ends the run as one
    :class:`SweepFailed` line.  Held around the whole distributed run, the client's closing included;
    after a failure it stays silenced (the client's reconnect loop logs when its event loop stops,
    later than any context could wait for)."""
    import logging

    import distributed  # noqa: F401  (its first import configures its loggers: set the level after)

    log = logging.getLogger("distributed.client")
    level = log.level
    log.setLevel(logging.CRITICAL)
    yield                # on an exception: not restored (see above)
    log.setLevel(level)


def _collect(client, ac, saver, engine, prog, poll, clock, no_worker_wait) -> None:
    last_done = last_check = clock()
    no_workers_since = None
    durations: list[float] = []

    def waiting(extra: float) -> None:    # a result held by a worker that does not answer
        if durations and clock() - last_done > max(STALL_FACTOR * statistics.median(durations), STALL_MIN):
            prog.stalled(len(saver.left), clock() - last_done, statistics.median(durations))

    while not ac.is_empty():
        if ac.has_ready():
            batch = ac.next_batch(block=False)
            # asked before the futures are released (then the scheduler forgets the tasks)
            lost = _suspicious_keys(client, [f.key for f in batch])
            for fut in batch:
                res = _result(fut, client, waiting)
                was_lost = fut.key in lost
                fut.release()
                del fut
                if saver.write(res, engine, was_lost):
                    prog.update(res.n)
                    durations.append(getattr(res, "seconds", 0.0) or 0.0)
                del res
            last_done = clock()
            continue
        time.sleep(poll)
        now = clock()
        if now - last_check < 1.0:
            continue
        last_check = now
        if getattr(client, "status", "running") in ("closed", "closing"):
            raise SweepFailed("lost the dask scheduler (the client was closed)")
        n = _worker_count(client)
        if n == 0:
            no_workers_since = no_workers_since or now
            if now - no_workers_since > no_worker_wait:
                raise SweepFailed(f"no dask worker for {now - no_workers_since:.0f} s (all workers lost)",
                                  advice="start workers (or drop --scheduler)")
        else:
            no_workers_since = None
        med = statistics.median(durations) if durations else None
        wait = now - last_done
        if med is not None and wait > max(STALL_FACTOR * med, STALL_MIN):
            prog.stalled(len(saver.left), wait, med)


def _result(fut, client, waiting: Callable[[float], None] = lambda s: None, step: float = 5.0):
    """The future's result (fetched from the worker that holds it: ``waiting(s)`` is called every
    ``step`` s while that worker does not answer, e.g. when it is stopped); a cancelled future or a
    closed connection means the scheduler is lost."""
    t0 = time.monotonic()
    while True:
        try:
            return fut.result(timeout=step)
        except TimeoutError:
            if getattr(client, "status", "running") in ("closed", "closing"):
                raise SweepFailed("lost the dask scheduler (the client was closed)") from None
            waiting(time.monotonic() - t0)
            continue
        except BaseException as exc:
            from ..io.interrupts import caused_by_interrupt

            if caused_by_interrupt(exc):
                raise
            name = type(exc).__name__
            if "Cancelled" in name or "CommClosed" in name or "StreamClosed" in name or fut.cancelled():
                raise SweepFailed(f"lost the dask scheduler ({name})",
                                  advice="restart the scheduler and its workers (or drop --scheduler)") from None
            if name == "KilledWorker":
                raise SweepFailed(f"a chunk's task killed every worker that ran it (KilledWorker: {exc})",
                                  advice="run with --serial to find the point that crashes") from None
            raise
