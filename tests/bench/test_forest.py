"""``python -m saac.bench forest``: every study's probability of improvement with its CI, read from
the committed results folders; the committed figure's table is the one they give today."""

from __future__ import annotations

from pathlib import Path

import pytest

from saac.bench.forest import COMPARISONS, forest, forest_rows, verdict

ROOT = Path(__file__).resolve().parents[2]
RESULTS = ROOT / "docs/results"


def test_the_forest_reads_each_comparison_from_its_folder():
    rows = {(r["comparison"], r["study"]): r for r in forest_rows(RESULTS)}
    sa3c = rows[("SA3C > A3C-LSTM", "MinAtar, 2M frames, s = 4")]
    assert (sa3c["p"], sa3c["low"], sa3c["high"], sa3c["runs"]) == (0.36, 0.12, 0.64, 5)  # minatar_s4_2m/aggregate.csv
    assert verdict(sa3c) == "level (CI holds 0.5)"
    assert verdict(rows[("SDDPG > DDPG", "MountainCar + LunarLander")]) == "behind"
    assert verdict(rows[("SA-DQN > DQN", "MinAtar, 150k frames")]) == "ahead"
    assert all(c.family in {"A3C family", "DDPG family", "ACER family", "DQN family"} for c in COMPARISONS)


def test_the_committed_forest_is_what_the_committed_folders_give(tmp_path):
    table = forest(RESULTS, tmp_path)
    for name in ("forest.md", "forest.csv"):
        assert (tmp_path / name).read_text() == (RESULTS / name).read_text(), f"re-make docs/results/{name}: {table}"
    assert (tmp_path / "forest.png").stat().st_size > 10_000
    assert table.strip() in (ROOT / "docs/results.md").read_text()  # the results page opens with it


def test_no_study_found_is_refused(tmp_path):
    with pytest.raises(ValueError, match=r"no study of saac\.bench\.forest\.COMPARISONS found"):
        forest(tmp_path)
