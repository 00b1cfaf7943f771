"""Faults a user meets in a results folder, tried through the CLI: a corrupted ``config.json`` or
``state.json`` is named with what to do, a report never leaves a run out silently, and every
report names the code its numbers came from (and warns when that may be other code)."""

from __future__ import annotations

import json
import re
import subprocess
import warnings
from pathlib import Path

import pytest

import saac
from saac.bench import from_preset, report
from saac.bench.__main__ import main
from saac.bench.protocol import claim_results
from saac.bench.provenance import OtherCodeWarning, code_identity, describe
from saac.bench.runner import run_dir, write_json

ENV = "saac/CueRecall-v0"
BOUNDS = json.dumps({ENV: [-1.0, 1.0]})  # no random-policy episodes: the tests stay fast
OTHER_CODE = {"version": "0.0.1", "commit": "0" * 40, "dirty": False}


def _folder(results: Path, runs: int = 2) -> None:
    """A results folder of A3C-LSTM runs on CueRecall, written by hand (done, tested)."""
    cfg = from_preset("demo", models=["A3C-LSTM"], runs=runs, test_seeds=2)
    claim_results(cfg, results)
    for r in range(runs):
        history = [{"update": u, "frames": 320 * u, "val_mean": 0.1 * u + r, "val_std": 0.0, "wall_s": 1.0} for u in range(3)]
        write_json(run_dir(results, ENV, "A3C-LSTM", r) / "state.json",
                   {"env": ENV, "model": "A3C-LSTM", "run": r, "status": "done", "history": history,
                    "tests": {"map": [float(r), float(r) + 1.0]}})  # fmt: skip


def _report_argv(results: Path, *more: str) -> list[str]:
    return ["report", str(results), "--no-plots", "--reps", "20", "--score-bounds", BOUNDS, *more]


def _edit_config(results: Path, **changes: object) -> None:
    path = results / "config.json"
    saved = json.loads(path.read_text())
    for k, v in changes.items():
        if v is None:
            saved.pop(k, None)
        else:
            saved[k] = v
    path.write_text(json.dumps(saved))


def test_a_corrupted_config_json_is_named_with_what_to_do_by_run_and_report(tmp_path, capsys):
    _folder(tmp_path)
    (tmp_path / "config.json").write_text("")  # cut short: a full disk, an editor
    said = f"error: {tmp_path / 'config.json'} is not valid JSON (Expecting value: line 1 column 1 (char 0)); it holds the folder's settings"
    assert main(_report_argv(tmp_path)) == 2
    err = capsys.readouterr().err
    assert err.startswith(said) and "restore it from a copy, or start another --results folder" in err
    argv = ["run", "--preset", "demo", "--models", "A3C-LSTM", "--runs", "2", "--test-seeds", "2", "--results", str(tmp_path),
            "--executor", "inline", "--no-progress"]  # fmt: skip
    assert main(argv) == 2
    assert capsys.readouterr().err.startswith(said)
    assert not (tmp_path / "report").exists()


def test_a_run_whose_state_json_is_corrupted_fails_the_report_naming_it_unless_skipped(tmp_path, capsys):
    _folder(tmp_path, runs=3)
    bad = run_dir(tmp_path, ENV, "A3C-LSTM", 1) / "state.json"
    bad.write_text('{"env": "saac/CueRecall-v0", "hist')
    named = f"saac/CueRecall-v0 A3C-LSTM run 1: {bad} is not valid JSON"
    assert main(_report_argv(tmp_path)) == 2
    err = capsys.readouterr().err
    assert "1 run(s) of" in err and named in err and "--skip-unreadable" in err
    assert not (tmp_path / "report" / "table2.md").exists()  # no table published without it
    # asked to skip it: the tables leave it out and every Markdown file says so
    assert main(_report_argv(tmp_path, "--skip-unreadable")) == 0
    captured = capsys.readouterr()
    assert f"warning: left out of the report, its state.json cannot be read: {named}" in captured.err
    assert "(2/3 runs)" in captured.out
    for md in ("table2.md", "table3.md", "aggregate.md"):
        text = (tmp_path / "report" / md).read_text()
        assert f"Left out, their state.json could not be read:\n- {named}" in text, md
    # run names it too, with what to do, and trains nothing else (the other runs are done)
    argv = ["run", "--preset", "demo", "--models", "A3C-LSTM", "--runs", "3", "--test-seeds", "2", "--results", str(tmp_path),
            "--executor", "inline", "--no-progress"]  # fmt: skip
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert f"{bad} is not valid JSON" in err and f"delete its folder {bad.parent} and call run again" in err


def test_config_json_and_every_report_file_name_the_code_and_a_rereport_is_byte_for_byte(tmp_path):
    _folder(tmp_path)
    code = code_identity()
    assert json.loads((tmp_path / "config.json").read_text())["codes"] == [code]
    assert code["version"] == saac.__version__
    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=Path(saac.__file__).parent, capture_output=True, text=True)
    if head.returncode == 0:  # a checkout: its commit, and whether its files differ from it
        assert code["commit"] == head.stdout.strip() and isinstance(code["dirty"], bool)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", OtherCodeWarning)  # a dirty tree cannot be told from other code
        first = report(tmp_path, plots=False, reps=20, score_bounds=json.loads(BOUNDS))
        files = {f: f.read_bytes() for f in first.files}
        second = report(tmp_path, plots=False, reps=20, score_bounds=json.loads(BOUNDS))
    assert {f: f.read_bytes() for f in second.files} == files  # nothing changed: the same bytes
    same = not code["dirty"] and code["commit"] is not None
    want = (
        f"Code: trained and reported by {describe(code)}."
        if same
        else f"Code: trained by {describe(code)}; this report by {describe(code)}."
    )
    assert first.code == want
    for f in first.files:
        if f.suffix == ".md":
            assert f.read_text().endswith(f"\n{want}\n"), f.name


def test_a_folder_resumed_or_reported_on_other_code_warns_and_records_both(tmp_path, capsys):
    _folder(tmp_path)
    _edit_config(tmp_path, codes=[OTHER_CODE])
    assert main(_report_argv(tmp_path)) == 0
    err = capsys.readouterr().err
    other = "saac 0.0.1 at commit 000000000000 (clean tree)"
    assert f"warning: {str(tmp_path)!r}: Code: trained by {other}; this report by {describe(code_identity())}." in err
    assert (
        (tmp_path / "report" / "table2.md")
        .read_text()
        .endswith(f"Code: trained by {other}; this report by {describe(code_identity())}.\n")
    )
    with pytest.warns(OtherCodeWarning, match=re.escape(f"was written by {other}; this call (resuming and adding runs) runs")):
        claim_results(from_preset("demo", models=["A3C-LSTM"], runs=2, test_seeds=2), tmp_path)
    assert json.loads((tmp_path / "config.json").read_text())["codes"] == [OTHER_CODE, code_identity()]


def test_a_folder_written_before_codes_were_recorded_still_resumes_and_rereports(tmp_path):
    _folder(tmp_path)
    _edit_config(tmp_path, codes=None)
    with pytest.warns(OtherCodeWarning):
        rep = report(tmp_path, plots=False, reps=20, score_bounds=json.loads(BOUNDS))
    assert (
        rep.code
        == f"Code: trained by code not recorded (written before saac recorded it); this report by {describe(code_identity())}."
    )
    assert "| saac/CueRecall-v0 | 1.50 ± 0.50 |" in rep.table2
    with pytest.warns(OtherCodeWarning, match="written by code not recorded"):
        claim_results(from_preset("demo", models=["A3C-LSTM"], runs=2, test_seeds=2), tmp_path)
    assert json.loads((tmp_path / "config.json").read_text())["codes"] == [code_identity()]


def test_without_git_the_commit_is_none_and_nothing_fails(monkeypatch):
    monkeypatch.setenv("PATH", str(Path("no-such-folder").resolve()))  # git cannot be found
    code = code_identity.__wrapped__()
    assert code == {"version": saac.__version__, "commit": None, "dirty": None}
    assert describe(code) == f"saac {saac.__version__} (no git commit: installed without its repository)"
