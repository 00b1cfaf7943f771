"""Every run records the machine it ran on (``saac.bench.provenance.machine_identity`` in its
``state.json``: the CPU model, torch's CPU kernels, its threads, torch's, numpy's and python's
versions), and ``report`` warns on stderr, leaving its files as they are, when a folder's runs
ran on different kinds of CPU (runs written before the machines were recorded count as unknown)."""

from __future__ import annotations

import json
import platform
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch

from saac.bench import RunOptions, from_preset, report, run
from saac.bench.__main__ import main
from saac.bench.protocol import claim_results
from saac.bench.provenance import OtherCodeWarning, OtherMachineWarning, cpu_model, machine_identity
from saac.bench.runner import read_json, run_dir, write_json

ENV = "saac/CueRecall-v0"
BOUNDS = {ENV: [-1.0, 1.0]}  # no random-policy episodes: the tests stay fast
OTHER = {"cpu": "Other CPU 9000", "cpu_capability": "AVX2", "threads": 4, "torch": torch.__version__,
         "numpy": np.__version__, "python": platform.python_version()}  # fmt: skip


def test_every_run_records_the_machine_it_ran_on_and_a_resume_elsewhere_adds_it(tmp_path, one_torch_thread):
    cfg = from_preset("dqn", models=["DQN"], envs=["saac/MinAtar-Breakout-v0"], runs=1, frames=100, learning_starts=50,
                      buffer_size=200, val_every=50, val_episodes=1, test_seeds=1, test_episodes=1, max_eval_steps=20)  # fmt: skip
    assert [o["status"] for o in run(cfg, tmp_path, RunOptions(executor="inline", progress=False))] == ["done"]
    path = run_dir(tmp_path, cfg.envs[0], "DQN", 0) / "state.json"
    here = read_json(path)["machines"]
    assert here == [machine_identity()] and sorted(here[0]) == ["cpu", "cpu_capability", "numpy", "python", "threads", "torch"]
    assert here[0]["cpu"] == cpu_model() and here[0]["cpu"]  # /proc/cpuinfo's model name (or the platform's)
    assert here[0]["cpu_capability"] == torch.backends.cpu.get_cpu_capability()
    assert (here[0]["threads"], here[0]["torch"], here[0]["numpy"]) == (1, torch.__version__, np.__version__)  # inline: 1 thread
    # the same run trained elsewhere and tested here: both machines
    state = read_json(path)
    write_json(path, {**state, "status": "testing", "tests": {}, "machines": [OTHER]})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", OtherCodeWarning)  # a dirty tree cannot be told from other code
        run(cfg, tmp_path, RunOptions(executor="inline", progress=False))
    assert read_json(path)["machines"] == [OTHER, machine_identity()]


def _folder(results: Path, machines: list[list[dict[str, Any]] | None]) -> None:
    """A results folder of A3C-LSTM runs on CueRecall written by hand (done, tested), run r having
    ``machines[r]`` (None: written before the machines were recorded)."""
    cfg = from_preset("demo", models=["A3C-LSTM"], runs=len(machines), test_seeds=2)
    claim_results(cfg, results)
    for r, ran_on in enumerate(machines):
        history = [{"update": u, "frames": 320 * u, "val_mean": 0.1 * u + r, "val_std": 0.0, "wall_s": 1.0} for u in range(3)]
        state = {"env": ENV, "model": "A3C-LSTM", "run": r, "status": "done", "history": history,
                 "tests": {"map": [float(r), float(r) + 1.0]}}  # fmt: skip
        if ran_on is not None:
            state["machines"] = ran_on
        write_json(run_dir(results, ENV, "A3C-LSTM", r) / "state.json", state)


def _report(results: Path) -> tuple[list[str], dict[str, bytes]]:
    """The machine warnings of a report of ``results`` and the bytes of every file it wrote."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        warnings.simplefilter("ignore", OtherCodeWarning)  # a dirty tree cannot be told from other code
        rep = report(results, plots=False, reps=20, score_bounds=BOUNDS)
    said = [str(w.message) for w in caught if issubclass(w.category, OtherMachineWarning)]
    return said, {f.name: f.read_bytes() for f in rep.files}


def test_report_warns_on_stderr_when_the_runs_ran_on_different_cpus_and_writes_the_same_files(tmp_path, capsys):
    here = machine_identity()
    _folder(tmp_path / "mixed", [[here], [OTHER], None])
    _folder(tmp_path / "same", [[here], [{**here, "threads": 8}], None])  # the threads alone: the same kind of CPU
    said, mixed = _report(tmp_path / "mixed")
    quiet, same = _report(tmp_path / "same")
    kind = f"{here['cpu']} ({here['cpu_capability']})"
    assert said == [f"{str(tmp_path / 'mixed')!r}: the runs ran on 2 kinds of CPU (1 run(s) on {kind}; 1 run(s) on Other CPU 9000 "
                    "(AVX2); 1 run(s) not recorded): a run re-run on the same kind of CPU gives the same numbers bit for bit, on "
                    "another kind only statistically"] and quiet == []  # fmt: skip
    assert mixed == same  # committed reports re-report byte for byte: no line about it in the files
    assert main(["report", str(tmp_path / "mixed"), "--no-plots", "--reps", "20", "--score-bounds", json.dumps(BOUNDS)]) == 0
    err = capsys.readouterr().err
    assert f"warning: {said[0]}\n" in err  # one line on stderr, as the other warnings


UNKNOWN_CPU = {**OTHER, "cpu": None, "cpu_capability": None}
"""A machine whose CPU could not be told."""


@pytest.mark.parametrize("machines", [[None, None], [[machine_identity()], None], [[OTHER], [OTHER, OTHER]],
                                      [[UNKNOWN_CPU], [machine_identity()]]])  # fmt: skip
def test_unknown_machines_alone_or_one_kind_of_cpu_do_not_warn(machines, tmp_path):
    _folder(tmp_path, machines)
    assert _report(tmp_path)[0] == []
