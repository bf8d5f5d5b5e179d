"""What the benchmarks share (imported from ``benchmarks/``, not a benchmark of its own).

* :func:`reference_threshold`: a threshold as main at 3bc1d3c computed it (issue 17's baseline,
  "today" in docs/performance.md): the model built from scratch (the geometry and structure caches
  of ``Model.from_params`` emptied first), the reference scan + bisection (``search="reference"``)
  and the critical mode described.
* :class:`PointByPoint`: a model whose ``rates`` (a batch of states in one compiled call) is one
  ``Model.rate`` call per state, as the Lyapunov coefficient evaluated its stencil before the
  batching (the former method's cost in ``bench_threshold.py``; the same numbers).
* :func:`eta_gap_study`: the eta x gap threshold map of the sweep benchmarks (``bench_sweep.py``,
  ``bench_large_store.py``): a side x side grid, eta 1.2-4, gap 0.1-0.6 mm, criticality none; as the
  raw study (a dict for ``parse_study``) or, :func:`eta_gap_toml`, as the text of a study file.
* :class:`MemorySampler`: the peak resident memory of a process and of the largest of its children,
  sampled on a thread (psutil; ``bench_client_memory.py``, ``bench_large_store.py``).
"""
from __future__ import annotations

import threading

#: the axes of the eta x gap benchmark map: name -> (start, stop, unit)
ETA_GAP_AXES = {"eta": (1.2, 4.0, "1"), "gap": (0.1, 0.6, "mm")}


def clear_model_caches() -> None:
    """Empty the channel geometry and structure caches of ``Model.from_params`` (a point not met before)."""
    from phonation_sweep.physics import model as model_mod

    model_mod._geometry.cache_clear()
    model_mod._structure.cache_clear()


def reference_threshold(params, **kw):
    """The former method's threshold of ``params`` (a ThresholdResult): model built anew, reference
    search, the critical mode described; ``kw`` go to ``find_threshold``."""
    from phonation_sweep.physics.model import Model
    from phonation_sweep.solvers.threshold import find_threshold

    clear_model_caches()
    return find_threshold(Model.from_params(params), search="reference", **kw)


class PointByPoint:
    """``model`` with ``rates(Y, drive, phase)`` evaluated row by row by ``model.rate``; every other
    attribute is the model's."""

    def __init__(self, model):
        self._model = model

    def __getattr__(self, name):
        return getattr(self._model, name)

    def rates(self, Y, drive, phase=1):
        import numpy as np

        return np.array([self._model.rate(y, drive, phase=phase) for y in Y])


def eta_gap_study(side: int, title: str = "benchmark", **extra) -> dict:
    """The raw study of the side x side eta x gap threshold map (``extra``: more top-level keys)."""
    return {"title": title, **extra,
            "axes": {k: {"start": a, "stop": b, "num": side, "unit": u} for k, (a, b, u) in ETA_GAP_AXES.items()},
            "threshold": {"criticality": "none"}}


def eta_gap_toml(side: int, title: str = "large threshold grid") -> str:
    """The same study as the text of a study file."""
    axes = "".join(f'[axes.{k}]\nstart = {a}\nstop = {b}\nnum = {side}\nunit = "{u}"\n'
                   for k, (a, b, u) in ETA_GAP_AXES.items())
    return f'title = "{title}"\n{axes}[threshold]\ncriticality = "none"\n'


class MemorySampler:
    """Peak RSS [bytes] of the process ``pid`` (default: this one) and, with ``children``, of the
    largest of its child processes (recursively), sampled every ``every`` s on a daemon thread
    (psutil) from construction until :meth:`stop`.  ``book(rss, child_rss)`` is called with each
    sample (e.g. to book it to a phase); :meth:`sample` takes one at once.  A process that has just
    exited gives no sample."""

    def __init__(self, pid: int | None = None, every: float = 0.05, children: bool = False, book=None):
        import psutil

        self._error = psutil.Error
        self.ps, self.children, self.book = psutil.Process(pid), children, book
        self.peak = self.child_peak = 0
        self._lock = threading.Lock()
        self._done = threading.Event()
        self._thread = threading.Thread(target=self._run, args=(every,), daemon=True)
        self._thread.start()

    def _run(self, every: float) -> None:
        while not self._done.is_set():
            self.sample()
            self._done.wait(every)

    def sample(self) -> None:
        with self._lock:
            try:
                rss = self.ps.memory_info().rss
                child = max((c.memory_info().rss for c in self.ps.children(recursive=True)), default=0) \
                    if self.children else 0
            except self._error:
                return
            self.peak, self.child_peak = max(self.peak, rss), max(self.child_peak, child)
            if self.book is not None:
                self.book(rss, child)

    def stop(self) -> tuple[int, int]:
        """Stop sampling: (peak RSS, peak RSS of the largest child) [bytes]."""
        self._done.set()
        self._thread.join()
        return self.peak, self.child_peak
