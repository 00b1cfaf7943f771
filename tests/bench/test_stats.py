"""The protocol's statistics and seeds on hand-made numbers and hand-made results folders."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from saac.bench import from_preset, report
from saac.bench.protocol import claim_results
from saac.bench.runner import run_dir, write_json
from saac.eval.seeds import SeedPlan
from saac.eval.stats import best_and_avg, mean_std, median_iqr


def test_best_is_the_best_runs_mean_and_std_and_avg_is_over_run_means():
    runs = [[1.0, 2.0, 3.0], [4.0, 5.0, 9.0], [0.0, 0.0, 0.0]]
    ba = best_and_avg(runs)
    assert ba.best_run == 1
    assert ba.best.mean == pytest.approx(6.0) and ba.best.std == pytest.approx(np.std([4.0, 5.0, 9.0]))
    assert ba.run_means == pytest.approx((2.0, 6.0, 0.0))
    assert ba.avg.mean == pytest.approx(8.0 / 3) and ba.avg.std == pytest.approx(np.std([2.0, 6.0, 0.0]))
    assert ba.avg.n == 3 and ba.best.n == 3
    with pytest.raises(ValueError):
        best_and_avg([])
    with pytest.raises(ValueError):
        mean_std([])


def test_median_and_iqr_over_runs_cut_to_the_shortest_curve():
    med, q25, q75 = median_iqr([[0, 1, 2, 9], [1, 2, 3], [2, 3, 4], [3, 4, 5]])
    assert len(med) == 3
    assert med.tolist() == [1.5, 2.5, 3.5]
    assert q25.tolist() == [0.75, 1.75, 2.75] and q75.tolist() == [2.25, 3.25, 4.25]


@pytest.mark.parametrize("base,n_envs,n_test", [(0, 16, 10), (7, 64, 10), (0, 1500, 10), (3, 4, 2000)])
def test_validation_seeds_never_overlap_training_or_test_seeds(base, n_envs, n_test):
    plan = SeedPlan(base, n_envs, n_test)
    train = [set(plan.training(r)) for r in range(5)]
    test = set(plan.test)
    assert len(test) == n_test and all(len(t) == n_envs for t in train)
    assert plan.validation not in test and all(plan.validation not in t for t in train)
    assert all(not (t & test) for t in train)
    assert all(not (a & b) for i, a in enumerate(train) for b in train[i + 1 :])
    assert all(plan.train_seed(r) == min(train[r]) for r in range(5))


def _fake_run(results, env, model, r, tests, history):
    d = run_dir(results, env, model, r)
    write_json(d / "state.json", {"env": env, "model": model, "run": r, "status": "done", "history": history, "tests": tests})


def test_report_tables_from_hand_made_results(tmp_path):
    cfg = from_preset("demo", models=["A3C-LSTM", "SA3C"], runs=3, schemes=["map", "sample", "vote5"], table_scheme="vote5")
    claim_results(cfg, tmp_path)
    env = cfg.envs[0]
    hist = lambda v: [{"update": u, "frames": u * 320, "val_mean": v + u, "val_std": 0.0, "wall_s": 0.0} for u in range(3)]  # noqa: E731
    base = {"A3C-LSTM": [[1, 1, 1], [2, 4, 6], [0, 1, 2]], "SA3C": [[5, 7, 9], [3, 3, 3], [10, 0, 2]]}
    for m, runs in base.items():
        for r, scores in enumerate(runs):
            tests = {"map": [float(s) for s in scores]}
            if m == "SA3C":
                tests.update(vote5=[float(s) + 1 for s in scores], sample=[float(s) - 1 for s in scores])
            _fake_run(tmp_path, env, m, r, tests, hist(r))
    rep = report(tmp_path, plots=True)
    with open(tmp_path / "report" / "table2.csv", newline="") as f:
        rows = {row["model"]: row for row in csv.DictReader(f)}
    # A3C-LSTM is deterministic: Table 2 uses its MAP scores; best run is run 1 (mean 4)
    a = rows["A3C-LSTM"]
    assert a["scheme"] == "map" and int(a["best_run"]) == 1
    assert float(a["best_mean"]) == pytest.approx(4.0) and float(a["best_std"]) == pytest.approx(np.std([2, 4, 6]))
    assert float(a["avg_mean"]) == pytest.approx(np.mean([1, 4, 1])) and float(a["avg_std"]) == pytest.approx(np.std([1, 4, 1]))
    # SA3C: the vote-5 scores (each +1); best run 0 (mean 8)
    s = rows["SA3C"]
    assert s["scheme"] == "vote5" and int(s["best_run"]) == 0 and float(s["best_mean"]) == pytest.approx(8.0)
    assert float(s["avg_mean"]) == pytest.approx(np.mean([8, 4, 5]))
    assert "4.00 ± 1.63" in rep.table2 and "8.00 ± 1.63" in rep.table2
    # Table 3 only lists the stochastic-activation model, one row per scheme, MAP/1/5 labels
    with open(tmp_path / "report" / "table3.csv", newline="") as f:
        t3 = {(row["model"], row["label"]): row for row in csv.DictReader(f)}
    assert set(t3) == {("SA3C", "MAP"), ("SA3C", "1"), ("SA3C", "5")}
    assert float(t3["SA3C", "1"]["best_mean"]) == pytest.approx(6.0)
    assert float(t3["SA3C", "MAP"]["avg_mean"]) == pytest.approx(np.mean([7, 3, 4]))
    # Fig. 2 was drawn from the validation histories
    assert (tmp_path / "report" / f"fig2_training_{env.replace('/', '-')}.png").stat().st_size > 1000
    assert json.loads((tmp_path / "config.json").read_text())["identity"]["table_scheme"] == "vote5"


def test_partial_results_say_how_many_runs_they_hold(tmp_path):
    cfg = from_preset("demo", models=["A3C-LSTM"], runs=3)
    claim_results(cfg, tmp_path)
    _fake_run(tmp_path, cfg.envs[0], "A3C-LSTM", 0, {"map": [1.0, 2.0]}, [])
    _fake_run(tmp_path, cfg.envs[0], "A3C-LSTM", 1, {}, [])  # trained, not tested yet
    rep = report(tmp_path, plots=False)
    assert "(1/3 runs)" in rep.table2
