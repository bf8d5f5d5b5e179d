"""The end of a sweep in bounded memory: the summary decoded block by block, the message table
built chunk by chunk, and the shard swap of a finished ``.zarr`` result undone after a crash."""
from __future__ import annotations

import os
from collections import Counter

import numpy as np
import pytest

from phonation_sweep.cli.main import main
from phonation_sweep.io.output import decode_cube
from phonation_sweep.sweeps import sweep_summary as summary_mod
from phonation_sweep.sweeps.cube import MessageTableBuilder, message_table
from phonation_sweep.sweeps.study import parse_study
from phonation_sweep.sweeps.sweep import open_cube, run_sweep


def _point(study, values):
    """Points and runs of every kind: failed points, messages, run states, skipped runs."""
    eta, gap = values["eta"], values["gap"] * 1e3
    if eta == 1.5 and gap > 0.35:
        return {"status": "failed", "message": f"synthetic failure at gap {gap:g} mm"}
    state = ["periodic", "subharmonic" if gap < 0.25 else "unsettled"]
    res = {"status": "ok" if eta < 3 else "none", "message": "" if eta < 3 else "stable for U0 in [0.01, 12] m/s",
           "U0_crit": eta * gap, "f_crit": 100.0, "kind": "flutter" if eta < 3 else "none",
           "criticality": "not computed", "P_sub_crit": 1.0, "U0_run": [2.2, 2.4],
           "run_status": ["ok", "failed" if eta == 2.0 else "ok"], "run_message": ["", "x" if eta == 2.0 else ""],
           "run_state": state, "F0": [150.0, np.nan]}
    return res


def _study():
    return parse_study({"title": "finish", "chunk_size": 3,
                        "axes": {"eta": {"values": [1.5, 2.0, 2.5, 3.0, 3.5], "unit": "1"},
                                 "gap": {"values": [0.2, 0.3, 0.4, 0.5], "unit": "mm"}},
                        "threshold": {"criticality": "none"},
                        "nonlinear": {"U0_ratio": [1.1, 1.2], "duration": {"value": 0.01, "unit": "s"},
                                      "measures": ["F0"]}}, name="finish")


def _whole_cube_counts(path) -> tuple[Counter, Counter]:
    """The counts from the whole decoded cube at once (what the summary did before)."""
    with open_cube(path) as raw:
        ds = decode_cube(raw)
        return Counter(np.asarray(ds.status.values).ravel().tolist()), \
            Counter(summary_mod.run_states(ds).ravel().tolist())


@pytest.mark.parametrize("suffix", [".nc", ".zarr"])
def test_summary_in_blocks_counts_what_the_whole_cube_holds(tmp_path, monkeypatch, suffix):
    out = run_sweep(_study(), tmp_path / f"f{suffix}", serial=True, progress=False, point_fn=_point)
    whole = summary_mod.sweep_summary(out)
    points, runs = _whole_cube_counts(out)
    assert whole.startswith(f"20 points ({summary_mod._counts(points, summary_mod.POINT_WORDS)})"), whole
    assert points == {"ok": 10, "none": 8, "failed": 2} and runs["failed"] == 2 * 2 + 4   # failed points' runs too
    monkeypatch.setattr(summary_mod, "SUMMARY_BLOCK", 5)       # 4 points per row: one row per block
    blocks = []
    real = summary_mod._blocks

    def counted(*a, **k):
        for b in real(*a, **k):
            blocks.append(b)
            yield b
    monkeypatch.setattr(summary_mod, "_blocks", counted)
    assert summary_mod.sweep_summary(out) == whole
    assert len(blocks) == 5 and all(b["status"].size == 4 for b in blocks)


def test_message_table_built_chunk_by_chunk_equals_the_sorted_table():
    rng = np.random.default_rng(3)
    texts = ["a", "b", "stable", "x y"]
    chunks = []
    for k in range(6):      # chunks of 10 points, entries within a chunk in any order
        ms = [(int(i), int(j), texts[int(t)]) for i, j, t in
              zip(rng.integers(0, 10, 7), rng.integers(-1, 2, 7), rng.integers(0, 4, 7))]
        chunks.append((10 * k, ms))
    b = MessageTableBuilder()
    for start, ms in chunks:
        b.add(start, ms)
    got = b.table()
    want = message_table([(s + i, j, t) for s, ms in reversed(chunks) for i, j, t in ms])
    for name in ("message_point", "message_run", "message_id"):
        assert got[name].dtype == np.int32 and np.array_equal(got[name], want[name]), name
    assert list(got["message"]) == list(want["message"])
    assert np.all(np.diff(got["message_point"]) >= 0)
    assert message_table([])["message_point"].shape == (0,)


def test_a_crash_in_the_shard_swap_is_undone_by_the_next_run(tmp_path, monkeypatch, capsys):
    """The finished result is rewritten beside the store and swapped in by two renames; a crash
    between them leaves only ``.X.zarr.replaced``: the next run puts it back (up to date), and an
    old copy left beside a store in place is removed."""
    import phonation_sweep.sweeps.sweep as sweep_mod

    monkeypatch.setattr(sweep_mod, "evaluate_point", _point)
    study = tmp_path / "finish.toml"
    study.write_text('title = "finish"\nchunk_size = 3\n[axes.eta]\nvalues = [1.5, 2.0, 3.5]\nunit = "1"\n'
                     '[axes.gap]\nvalues = [0.2, 0.4]\nunit = "mm"\n[threshold]\ncriticality = "none"\n'
                     '[nonlinear]\nU0_ratio = [1.1, 1.2]\nduration = {value = 0.01, unit = "s"}\nmeasures = ["F0"]\n')
    out = tmp_path / "f.zarr"
    cmd = ["sweep", str(study), "--out", str(out), "--serial", "--quiet"]
    assert main(cmd) == 0
    first = capsys.readouterr().out.strip().splitlines()[-1]
    aside = tmp_path / ".f.zarr.replaced"
    os.rename(out, aside)                   # crashed between the two renames
    calls = []
    monkeypatch.setattr(sweep_mod, "run_chunk", lambda *a, **k: calls.append(a))
    assert main(cmd) == 0
    said = capsys.readouterr().out
    assert "up to date" in said and not calls and not aside.exists() and out.is_dir(), said
    assert said.strip().splitlines()[-1] == first
    import shutil

    shutil.copytree(out, aside)             # crashed after the second rename: the old copy stays
    assert main(cmd) == 0 and not aside.exists() and not calls
    assert "up to date" in capsys.readouterr().out


@pytest.mark.parametrize("suffix", [".nc", ".zarr"])
def test_an_up_to_date_rerun_checks_each_chunk_once(tmp_path, monkeypatch, capsys, suffix):
    """The rerun rule verifies the whole cube; the summary line after it does not verify it again.
    A damaged chunk is still found by that one check (and repaired)."""
    import phonation_sweep.sweeps.sweep as sweep_mod
    from phonation_sweep.sweeps import verify

    monkeypatch.setattr(sweep_mod, "evaluate_point", _point)
    study = tmp_path / "finish.toml"
    study.write_text('title = "finish"\nchunk_size = 2\n[axes.eta]\nvalues = [1.5, 2.0, 3.5]\nunit = "1"\n'
                     '[axes.gap]\nvalues = [0.2, 0.4]\nunit = "mm"\n[threshold]\ncriticality = "none"\n')
    out = tmp_path / f"f{suffix}"
    cmd = ["sweep", str(study), "--out", str(out), "--serial", "--quiet"]
    assert main(cmd) == 0
    first = capsys.readouterr().out.strip().splitlines()[-1]
    seen = Counter()
    real = verify.array_checksum
    monkeypatch.setattr(verify, "array_checksum", lambda name, k, v: seen.update([(name, k)]) or real(name, k, v))
    assert main(cmd) == 0
    said = capsys.readouterr().out
    assert "up to date" in said and said.strip().splitlines()[-1] == first, said
    assert seen and max(seen.values()) == 1, seen.most_common(3)
    assert {k for _, k in seen if k >= 0} == {0, 1, 2}          # every chunk checked, once


@pytest.mark.slow
def test_the_client_keeps_no_study_per_chunk(tmp_path):
    """dask logs the last batches of messages of every connection; each task carries the study,
    so with dask's default (1000 batches) the client's process (holding a local cluster's
    scheduler) kept a copy of the study per chunk sent.  The sweep's cluster keeps a few."""
    import gc

    from distributed import Client

    from phonation_sweep.sweeps.cluster import MESSAGE_LOG_LENGTH, local_cluster
    from phonation_sweep.sweeps.collect import MIN_WINDOW
    from phonation_sweep.sweeps.study import Study
    from sweep_drivers import cheap_point

    study = parse_study({"title": "many chunks", "chunk_size": 1,
                         "axes": {"eta": {"start": 1.5, "stop": 4.0, "num": 80, "unit": "1"}},
                         "threshold": {"criticality": "none"}}, name="many")
    with local_cluster(1) as cluster, Client(cluster) as client:
        run_sweep(study, tmp_path / "m.zarr", client=client, point_fn=cheap_point, progress=False)
        gc.collect()
        copies = sum(1 for o in gc.get_objects() if isinstance(o, Study) and o is not study)
        logs = [c.recent_message_log.maxlen for c in cluster.scheduler.stream_comms.values()]
        assert logs and set(logs) == {MESSAGE_LOG_LENGTH}
        assert copies <= 2 * MESSAGE_LOG_LENGTH + MIN_WINDOW + 4 < study.n_chunks, copies
