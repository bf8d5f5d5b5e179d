"""The generators of docs/performance.md: verdicts and statistics come from the measured numbers
(synthetic ones here; nothing is timed), never from text written beside them."""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))

import performance_report  # noqa: E402
import search_statistics  # noqa: E402


def _inputs(ms_now, wall_two, cold, seed_tier="interpreted"):
    grid = {"n": 4, "max_rel_diff_U0_crit": 1e-5, "kind_agreement": 1.0, "kind_mismatch": []}
    th = {"grid": grid, "default_study": None, "preset_none": {"ms_today": 5.0, "ms_fast": 1.0},
          "preset_lyapunov": {"ms_today": 9.0, "ms_fast": 4.0}}
    sw = {"points": 16, "workers": 2, "wall_two": wall_two, "ratio_two": 1.9, "ratio_one": 0.97,
          "ms_cpu_serial": 2.0, "ms_cpu_one": 2.1, "ms_cpu_two": 2.2, "chunk_size": 4,
          "today": {"points": 16, "chunk_size": 4, "ms_cpu_today": 6.0, "ms_cpu_now": ms_now,
                    "ms_run_today": 7.0, "ms_run_now": 3.0}}
    st = {"cold": cold, "warm": 0.4, "cold_simulate": 11.0, "compile_on": 40.0, "warm_on": 1.5,
          "seed_auto": 15.0, "seed_off": 14.0, "seed_on": 50.0, "seed_auto_tier": seed_tier}
    return th, sw, st, [1.0, 2.0]


def test_performance_verdict_follows_the_numbers():
    text = performance_report.render(*_inputs(ms_now=0.4, wall_two=12.0, cold=9.0))
    verdict = next(line for line in text.splitlines() if line.startswith("Goals not met"))
    not_met, met = verdict.split("Goals met:")
    assert "16-point threshold map" in not_met and "cold `threshold --json`" in not_met
    assert "threshold per point inside a sweep" in met and "warm `threshold --json`" in met
    again = performance_report.render(*_inputs(ms_now=0.6, wall_two=9.0, cold=9.0))
    verdict = next(line for line in again.splitlines() if line.startswith("Goals not met"))
    assert "threshold per point inside a sweep" in verdict.split("Goals met:")[0]
    assert "16-point threshold map" in verdict.split("Goals met:")[1]
    assert "auto (the tier it ran)" in verdict.split("Goals met:")[1]     # auto ran the cheaper tier
    wrong = performance_report.render(*_inputs(ms_now=0.6, wall_two=9.0, cold=9.0, seed_tier="compiled"))
    verdict = next(line for line in wrong.splitlines() if line.startswith("Goals not met"))
    assert "auto (the tier it ran)" in verdict.split("Goals met:")[0]


def test_nonlinear_rows_flag_each_inlet_against_its_goal():
    def inlet(name, goal, now):
        return {"inlet": name, "drive": "U0 = 2.8 m/s", "duration": 1.0, "goal": goal, "rtol": 3e-6, "rate_fixed": 1.2, "rate_now": now,
                "ratio": now / 1.2, "n_accepted": 10, "n_rejected": 1, "n_stiff": 0, "n_eval": 50000,
                "samples": 50001, "load": [1.5, 0.5]}
    sim = {"inlets": [inlet("flow", 5.0, 5.1), inlet("cavity", 4.0, 3.9)], "cores": 2}
    text = performance_report.render(*_inputs(ms_now=0.4, wall_two=12.0, cold=9.0), sim)
    row = next(line for line in text.splitlines() if line.startswith("| cavity inlet"))
    assert "load 0.5-1.5" in row and "3.90" in row and "1.20 (fixed RK4" in row
    not_met, met = next(line for line in text.splitlines() if line.startswith("Goals not met")).split("Goals met:")
    assert "cavity inlet" in not_met and "flow inlet" in met


def test_search_cost_block_is_made_of_the_counts():
    def row(kind, eig, ref, growth, u):
        return {"fast": {"kind": kind, "U0_crit": u, "eig": eig, "growth": growth,
                         "phases": {"start": 1, "scan": growth - 3, "final point": 1}},
                "reference": {"kind": kind, "U0_crit": u, "eig": ref, "growth": ref, "phases": {}}}
    rows = [row("flutter", 14, 40, 12, 3.0), row("flutter", 16, 44, 13, 3.5), row("divergence", 20, 50, 30, 4.0)]
    t = {"side": 2, "kinds": ["flutter"] * 3 + ["divergence"], "U0_crit_count_map": [3.0, 3.5, 4.1],
         "median_U0_crit": 3.25, "ms_search_by_kind": {"flutter": 1.0, "divergence": 5.0}, "ms_search": 2.0,
         "ms_chunk": 2.5, "chunk_points": 400, "big_points": 10000, "big_chunks": 25, "ms_write_cpu": 10.0,
         "ms_write_wall": 20.0}
    text = search_statistics.render({"count": {"side": 2, "rows": rows}, "timings": t, "loads": [1.0, 1.5]})
    assert "| flutter | 2 | 15; 15.0 | 42; 42.0 | 12.5 | 1.00 ms |" in text
    assert "| divergence | 1 | 20; 20.0 | 50; 50.0 | 30 | 5.00 ms |" in text
    assert "median U0_crit is 3.25 m/s" in text and "bit for bit at 2 of 3 points" in text
    assert f"takes {50 / 134:.2f} of the reference's eigen-solves" in text
    assert "0.50 ms outside the search" in text and "0.50 s of the client's wall time" in text
