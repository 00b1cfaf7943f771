"""Every benchmark and the demo run end to end with tiny budgets (their tables print)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[1]


def script(argv: list[str], expect: str, **kwargs: Any) -> Any:
    """One case, named by its script (or its module after ``-m``)."""
    return pytest.param(argv, expect, id=argv[0] if argv[0] != "-m" else argv[1], **kwargs)


SCRIPTS = [
    script(["benchmarks/env_throughput.py", "--steps", "30", "--rounds", "1", "--kernel-frames", "10", "--vec-steps", "16"], "ratio"),
    script(["benchmarks/overhead.py", "--n-envs", "2", "--n-steps", "2", "--rounds", "1", "--fast-reps", "1"], "Rust SA layer"),
    script(["benchmarks/ddpg_overhead.py", "--net-arch", "16,16", "--batch-size", "8", "--warmup", "60", "--train-steps", "50",
            "--rounds", "1"], "PN-DDPG / DDPG"),
    script(["benchmarks/dqn_overhead.py", "--warmup", "60", "--updates", "5", "--train-steps", "5", "--rounds", "1"],
           "update: NN-DQN / DQN"),
    script(["benchmarks/optim_step.py", "--steps", "3", "--rounds", "1"], "ratio fused / torch"),
    script(["benchmarks/grouped_update.py", "--runs", "1,2", "--updates", "2", "--rounds", "1"], "separate / grouped per run"),
    script(["benchmarks/group_throughput.py", "--preset", "minatar-study", "--models", "SA3C", "--runs", "2", "--frames", "160", "--rounds", "1"], "group / separate"),
    script(["benchmarks/group_throughput.py", "--models", "SA-DQN", "--runs", "2", "--frames", "100", "--learning-starts", "50", "--rounds", "1"], "group / separate"),
    script(["benchmarks/group_study.py", "--runs", "2", "--frames", "800", "--group", "2", "--test-seeds", "2", "--reps", "50",
            "--results", "{tmp}", "--out", "{tmp}/report"], "P(grouped > alone)"),
    script(["benchmarks/atari_throughput.py", "--n-envs", "2", "--n-workers", "1", "--n-steps", "2", "--updates", "1"], "of floor"),
    script(["benchmarks/minatar_throughput.py", "--games", "Breakout,Seaquest", "--wide-envs", "4", "--narrow-envs", "2",
            "--n-steps", "2", "--env-steps", "20", "--updates", "1", "--rounds", "1"], "env share"),
    # the demo's runs are Ray tasks: under pytest-xdist it waits its turn with the other tests that start Ray
    script(["-m", "saac.demo", "--frames", "640", "--runs", "1", "--n-envs", "4", "--val-every", "4", "--test-seeds", "2",
            "--test-episodes", "1", "--schemes", "map,vote5", "--variance-steps", "10", "--results", "{tmp}"], "Best",
           marks=pytest.mark.xdist_group("ray")),
]  # fmt: skip


@pytest.mark.parametrize("argv,expect", SCRIPTS)
def test_script_runs_and_prints_its_table(argv, expect, tmp_path):
    argv = [a.replace("{tmp}", str(tmp_path / "results")) for a in argv]
    out = subprocess.run([sys.executable, *argv], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    assert expect in out.stdout
