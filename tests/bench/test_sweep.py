"""``python -m saac.bench sweep``: real protocol folders at two noise levels (SA3C at s = 2 and
s = 6, A3C-LSTM beside the first) read into one table and figure; the numbers are those of the
runs' own files (test scores, votes), the aggregate that of ``saac.eval.aggregate`` on them, and
folders that cannot form a sweep are refused by name."""

from __future__ import annotations

import math

import numpy as np
import pytest

from saac.bench import RunOptions, from_preset, run
from saac.bench.__main__ import main
from saac.bench.report import collect
from saac.bench.runner import read_json, run_dir
from saac.bench.sweep import sweep_report
from saac.eval.aggregate import aggregate, min_max_bounds, normalise, score_matrix

INLINE = RunOptions(executor="inline", progress=False)
TINY = dict(runs=2, frames=4 * 5 * 4, n_envs=4, n_steps=5, val_every=2, val_episodes=2, test_seeds=2, test_episodes=2,
            schemes=["map", "vote5"], table_scheme="vote5", variance_checkpoints=0, variance_steps=12, vote_states=2,
            lstm_hidden_size=8, head_dim=8, net_arch=[8])  # fmt: skip
ENV = "saac/CueRecall-v0"


@pytest.fixture(scope="module")
def folders(tmp_path_factory):
    root = tmp_path_factory.mktemp("sweep")
    made = {}
    for s, models in ((2.0, ["A3C-LSTM", "SA3C"]), (6.0, ["SA3C"])):
        cfg = from_preset("short", **TINY, models=models, neg_log_var=s)
        run(cfg, root / f"s{s:g}", INLINE)
        made[s] = root / f"s{s:g}"
    return made


def _scores(folder, model):
    return [float(np.mean(read_json(run_dir(folder, ENV, model, r) / "state.json")["tests"][
        "vote5" if model == "SA3C" else "map"])) for r in range(2)]  # fmt: skip


def test_the_sweep_puts_each_noise_level_beside_the_baseline_with_the_runs_own_numbers(folders, tmp_path):
    rep = sweep_report([folders[6.0], folders[2.0]], tmp_path / "out", reps=200)
    assert [p.label for p in rep.points] == ["SA3C s=6", "SA3C s=2", "A3C-LSTM"]  # least noise first, the baseline last
    assert [p.sigma for p in rep.points] == [math.exp(-3.0), math.exp(-1.0), 0.0]
    for p, (folder, model) in zip(rep.points, [(folders[6.0], "SA3C"), (folders[2.0], "SA3C"), (folders[2.0], "A3C-LSTM")]):
        scores = _scores(folder, model)
        assert p.per_env[ENV].point == pytest.approx(np.mean(scores)) and p.runs == (0, 1)
        assert min(scores) - 1e-9 <= p.per_env[ENV].low <= p.per_env[ENV].point <= p.per_env[ENV].high <= max(scores) + 1e-9
    # the disagreement is the share of probed steps whose 5 sampled greedy actions differ, mean over runs
    for p, folder in ((rep.points[0], folders[6.0]), (rep.points[1], folders[2.0])):
        shares = []
        for r in range(2):
            votes = np.load(run_dir(folder, ENV, "SA3C", r) / "probes" / "votes.npz")["votes"]
            shares.append(np.mean([len(set(row)) > 1 for row in votes]))
        assert p.disagreement is not None and p.disagreement.point == pytest.approx(np.mean(shares))
    assert rep.points[-1].disagreement is None and rep.points[-1].improvement is None  # A3C-LSTM has no noise to sample
    # the aggregate is saac.eval.aggregate's on the relabelled runs, normalised by the random policy and the best run
    _, recs2, _ = collect(folders[2.0])
    _, recs6, _ = collect(folders[6.0])
    cache = read_json(folders[2.0] / "random_scores.json")
    from saac.bench.report import RunRecord

    rel = [RunRecord(r.env, f"SA3C s={s}", r.run, r.dir, r.state) for s, recs in (("6", recs6), ("2", recs2))
           for r in recs if r.model == "SA3C"] + [r for r in recs2 if r.model == "A3C-LSTM"]  # fmt: skip
    matrix = score_matrix(rel, {(r.env, r.model): "map" if r.model == "A3C-LSTM" else "vote5" for r in rel})
    agg = aggregate(normalise(matrix, min_max_bounds(matrix, {ENV: cache[ENV]["score"]})), "A3C-LSTM", reps=200)
    for p in rep.points:
        assert p.iqm == agg.iqm[p.label]
        assert p.improvement == agg.improvement.get(p.label)
    # the files: a row per point, the figure, and the same bytes on a second call
    md = (tmp_path / "out" / "sweep.md").read_text()
    assert "| SA3C s=6 | 6 | 0.050 | 2 |" in md and "| A3C-LSTM | ∞ | 0.000 | 2 |" in md
    assert (tmp_path / "out" / "sweep.csv").read_text().count("\n") == 4
    import matplotlib.image

    assert matplotlib.image.imread(tmp_path / "out" / "sweep.png").ndim == 3
    before = {f.name: f.read_bytes() for f in rep.files}
    again = sweep_report([folders[6.0], folders[2.0]], tmp_path / "out", reps=200)
    assert {f.name: f.read_bytes() for f in again.files} == before


def test_the_cli_writes_the_sweep_and_bad_folders_are_named(folders, tmp_path, capsys):
    assert (
        main(["sweep", str(folders[2.0]), str(folders[6.0]), "--out", str(tmp_path / "cli"), "--reps", "50", "--no-plots"]) == 0
    )
    assert "| SA3C s=2 |" in capsys.readouterr().out and not (tmp_path / "cli" / "sweep.png").exists()
    # the same s twice, a folder without the model, no baseline, settings that differ besides s
    assert main(["sweep", str(folders[2.0]), str(folders[2.0]), "--out", str(tmp_path / "x")]) == 2
    assert "both hold s = 2" in capsys.readouterr().err
    assert main(["sweep", str(folders[6.0]), "--out", str(tmp_path / "x"), "--model", "FSA3C"]) == 2
    assert "holds no run of 'FSA3C'" in capsys.readouterr().err
    assert main(["sweep", str(folders[6.0]), "--out", str(tmp_path / "x")]) == 2
    assert "no folder holds the baseline 'A3C-LSTM'" in capsys.readouterr().err
    other = from_preset("short", **{**TINY, "runs": 1, "frames": 40}, models=["SA3C"], neg_log_var=3.0)
    run(other, tmp_path / "other", INLINE)
    assert main(["sweep", str(folders[2.0]), str(tmp_path / "other"), "--out", str(tmp_path / "x")]) == 2
    assert "differ in ['frames']" in capsys.readouterr().err
