"""A sweep driven from a subprocess (tests/test_sweep_robust.py): slow fake points, so that a
test can kill it, lock against it or watch it mid-run.

    python sweep_drivers.py OUT CHUNK_SIZE DELAY
"""
from __future__ import annotations

import sys
import time

from phonation_sweep.sweeps.study import parse_study
from phonation_sweep.sweeps.sweep import run_sweep


def study(chunk_size: int = 2):
    """24 cheap points (eta x gap), ``chunk_size`` per chunk."""
    return parse_study({"title": "robust", "chunk_size": chunk_size,
                        "axes": {"eta": {"values": [1.5, 2.0, 2.5, 3.0, 3.5, 4.0], "unit": "1"},
                                 "gap": {"values": [0.2, 0.3, 0.4, 0.5], "unit": "mm"}},
                        "threshold": {"criticality": "none"}}, name="robust")


def cheap_point(study, values, delay: float = 0.0):
    """Deterministic stand-in for a threshold point (U0_crit = eta * gap[mm]), ``delay`` s long."""
    if delay:
        time.sleep(delay)
    return {"status": "ok", "message": "", "U0_crit": values["eta"] * values["gap"] * 1e3,
            "f_crit": 100.0 * values["eta"], "kind": "flutter", "criticality": "not computed",
            "P_sub_crit": 1.0}


#: the text of a divergence point of the threshold solver (solvers/threshold.py), as long as the real one
DIVERGENCE_MESSAGE = "the static equilibrium branch folds (no equilibrium beyond U0_crit)"


def point_with_messages(study, values):
    """:func:`cheap_point`, but with a message at about 7 % of the points of the
    ``bench_large_store`` grid (eta > 3.8: divergence, as the real solver gives at one edge of the
    map), so that the cube has a message table of the real one's size (80k entries at 10^6 points)."""
    res = cheap_point(study, values)
    if values["eta"] > 3.8:
        res.update(kind="divergence", criticality="n/a (divergence)", f_crit=float("nan"),
                   message=DIVERGENCE_MESSAGE)
    return res


def main(argv: list[str]) -> int:
    out, chunk_size, delay = argv[0], int(argv[1]), float(argv[2])
    run_sweep(study(chunk_size), out, serial=True, progress=False,
              point_fn=lambda st, v: cheap_point(st, v, delay))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
