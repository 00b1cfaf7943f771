"""``python -m saac.bench export``: the finished runs' small files of a real protocol folder
copied out for a commit (no checkpoints, TensorBoard logs, progress files or locks), reporting the
same tables as the folder itself and resuming the study from a copy; a run not finished is left
out, earlier exports kept, and a folder of other settings refused."""

from __future__ import annotations

import json
import shutil

import pytest

from saac.bench import ConfigMismatch, RunOptions, from_preset, report, run
from saac.bench.__main__ import main
from saac.bench.protocol import RUN_FILES, claim_results, export_finished, folder_status
from saac.bench.runner import read_json, run_dir

INLINE = RunOptions(executor="inline", progress=False)
TINY = dict(runs=2, frames=4 * 5 * 4, n_envs=4, n_steps=5, val_every=2, val_episodes=2, test_seeds=2, test_episodes=2,
            schemes=["map", "vote5"], table_scheme="vote5", variance_checkpoints=2, variance_steps=12, vote_states=2,
            lstm_hidden_size=8, head_dim=8, net_arch=[8], models=["A3C-LSTM", "SA3C"])  # fmt: skip
ENV = "saac/CueRecall-v0"
TABLES = ("table2.md", "table2.csv", "table3.md", "table3.csv", "aggregate.csv", "aggregate_scores.csv")


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    root = tmp_path_factory.mktemp("study")
    cfg = from_preset("short", **TINY)
    run(cfg, root / "results", INLINE)
    report(root / "results", root / "results" / "report", plots=False, reps=100)  # caches the random scores
    return cfg, root / "results"


def _files(folder):
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file())


def test_export_copies_only_what_a_report_reads_and_reports_the_same_tables(study, tmp_path):
    cfg, results = study
    ex = export_finished(results, tmp_path / "out")
    assert sorted(ex.runs) == sorted((ENV, m, r) for m in cfg.models for r in range(2))
    assert ex.left == []
    got = _files(tmp_path / "out")
    assert sorted(str(f.relative_to(tmp_path / "out")) for f in ex.files) == got
    want = {"config.json", "random_scores.json"}
    for m in cfg.models:
        for r in range(2):
            src = run_dir(results, ENV, m, r)
            rel = src.relative_to(results)
            assert (src / "checkpoints").is_dir() and (src / "tb").is_dir()  # what stays behind exists there
            want |= {str(rel / n) for n in RUN_FILES}
            want |= {str(rel / "probes" / p.name) for p in (src / "probes").glob("*.npz")}
    assert set(got) == want
    assert any("probes/variance_" in f for f in got) and any(f.endswith("probes/votes.npz") for f in got)
    assert not any(x in f for f in got for x in ("checkpoints", "tb/", "progress.json", ".lock"))
    for f in got:
        assert (tmp_path / "out" / f).read_bytes() == (results / f).read_bytes()
    # the same tables, byte for byte, without measuring the random policy again
    report(tmp_path / "out", tmp_path / "rep", plots=False, reps=100)
    for name in TABLES:
        assert (tmp_path / "rep" / name).read_bytes() == (results / "report" / name).read_bytes(), name
    assert _files(tmp_path / "out") == got  # reading it wrote nothing into it


def test_a_run_not_finished_is_left_out_earlier_exports_stay_and_a_copy_resumes(study, tmp_path):
    cfg, results = study
    src = tmp_path / "results"
    shutil.copytree(results, src)
    export_finished(src, tmp_path / "out")  # all four runs
    # run 1 of SA3C stopped part way, and the folder grew by a run not started
    state_path = run_dir(src, ENV, "SA3C", 1) / "state.json"
    state_path.write_text(json.dumps({**read_json(state_path), "status": "training", "frames": 20}))
    claim_results(from_preset("short", **{**TINY, "runs": 3}), src)
    ex = export_finished(src, tmp_path / "out")
    assert (ENV, "SA3C", 1) in ex.left and (ENV, "SA3C", 2) in ex.left and (ENV, "A3C-LSTM", 2) in ex.left
    assert (ENV, "SA3C", 1) not in ex.runs and len(ex.runs) == 3
    # the earlier export of SA3C run 1 (finished then) is kept, unchanged
    kept = run_dir(tmp_path / "out", ENV, "SA3C", 1) / "state.json"
    assert read_json(kept)["status"] == "done"
    assert sorted(map(tuple, read_json(tmp_path / "out" / "config.json")["runs"])) == sorted(
        (ENV, m, r) for m in cfg.models for r in range(3)
    )
    # a copy of the export is a results folder: status reads it, and run skips the finished runs
    fresh = tmp_path / "fresh"
    export_finished(src, fresh)
    st = folder_status(fresh)
    assert st.cells[ENV, "SA3C"] == {"done": [0], "training": [], "not started": [1, 2]}
    summaries = run(from_preset("short", **TINY), fresh, INLINE)
    skipped = {(s["model"], s["run"]) for s in summaries if s.get("skipped")}
    assert skipped == {("A3C-LSTM", 0), ("A3C-LSTM", 1), ("SA3C", 0)}
    assert read_json(run_dir(fresh, ENV, "SA3C", 1) / "state.json")["status"] == "done"


def test_export_refuses_another_config_a_folder_inside_and_names_them(study, tmp_path, capsys):
    _, results = study
    other = tmp_path / "other"
    claim_results(from_preset("short", **{**TINY, "neg_log_var": 2.0}), other)
    with pytest.raises(ConfigMismatch, match="neg_log_var"):
        export_finished(results, other)
    with pytest.raises(ValueError, match="outside the results folder"):
        export_finished(results, results / "export")
    with pytest.raises(FileNotFoundError, match=r"no config\.json"):
        export_finished(tmp_path / "nothing", tmp_path / "out")
    assert main(["export", str(results), str(tmp_path / "cli")]) == 0
    assert "4 finished run(s) copied" in capsys.readouterr().out
    assert main(["export", str(results), str(other)]) == 2 and "another config" in capsys.readouterr().err
