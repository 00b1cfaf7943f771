"""Committed results folders still load, resume and re-report: two of them re-report byte for
byte (but the report's own code line; ``rereport.py`` checks every one), and resuming them
finds every run done, trains nothing and leaves their files as they were."""

from __future__ import annotations

import json
import shutil

import pytest

from saac.bench import ProtocolConfig, RunOptions, run
from tests.fingerprints.rereport import ROOT, rereport

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning")


@pytest.mark.parametrize("folder", ["ddpg_explore", "acer_minatar_t5"])
def test_a_committed_folder_re_reports_byte_for_byte(folder, tmp_path):
    assert rereport(folder, tmp_path) == []


@pytest.mark.parametrize("folder", ["acer_minatar_t5", "minatar_s4_2m"])  # complete folders: every run of their last call
def test_a_committed_folder_resumes_with_every_run_done(folder, tmp_path):
    src = ROOT / "docs/results" / folder
    results = tmp_path / folder
    results.mkdir()
    shutil.copy(src / "config.json", results / "config.json")
    shutil.copytree(src / "runs", results / "runs")
    before = {p.relative_to(results): p.read_bytes() for p in (results / "runs").rglob("*") if p.is_file()}
    cfg = ProtocolConfig(**json.loads((src / "config.json").read_text())["last_call"])
    out = run(cfg, results, RunOptions(executor="inline", progress=False))
    assert out and all(o["status"] == "done" for o in out)
    after = {p.relative_to(results): p.read_bytes() for p in (results / "runs").rglob("*") if p.is_file()}
    changed = [str(p) for p in after if before.get(p) != after[p]]
    assert after.keys() == before.keys() and not changed, changed
