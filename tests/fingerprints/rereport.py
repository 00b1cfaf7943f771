"""Re-reports committed results folders under ``docs/results`` into a scratch folder and
compares every file with the committed one: the same bytes, but the line that names the code of
the report (``Code: trained by ... this report by ...``). ``python tests/fingerprints/rereport.py
[folder ...]`` checks the named folders (default: every one with runs) and exits 1 naming each
file that differs."""

from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
_DQN, _DQN_ALL = "DQN,SA-DQN,NN-DQN", "Greedy-DQN,Eps10k-DQN,DQN,SA-DQN,NN-DQN"
_MINATAR5_PARTIAL = "saac/MinAtar-Asterix-v0,saac/MinAtar-Breakout-v0,saac/MinAtar-Freeway-v0,saac/MinAtar-Seaquest-v0"
_MINATAR_B = '{"saac/MinAtar-Breakout-v0": [0.42, 34.02], "saac/MinAtar-Asterix-v0": [0.64, 26.8]}'
COMMANDS: dict[str, list[tuple[str, list[str]]]] = {
    # folder -> (the output folder inside it, the report's arguments), as each folder's README gives them
    "acer_minatar_t20": [("", ["--baseline", "ACER", "--score-bounds", _MINATAR_B]),
                         ("vs_nn_acer", ["--baseline", "NN-ACER", "--score-bounds", _MINATAR_B, "--no-plots"])],
    "acer_minatar_t5": [("", ["--baseline", "ACER", "--score-bounds", _MINATAR_B]),
                        ("vs_nn_acer", ["--baseline", "NN-ACER", "--score-bounds", _MINATAR_B, "--no-plots"])],
    "ddpg_explore": [("", []), ("vs_td3", ["--baseline", "TD3", "--no-plots"])],
    "minatar_dqn": [("", ["--baseline", "DQN", "--models", _DQN]), ("vs_nn_dqn", ["--baseline", "NN-DQN", "--models", _DQN, "--no-plots"]),
                    ("controls", ["--baseline", "Greedy-DQN", "--models", _DQN_ALL]),
                    ("controls/vs_eps10k_dqn", ["--baseline", "Eps10k-DQN", "--models", _DQN_ALL, "--no-plots"])],
    "minatar_dqn5": [("partial", ["--baseline", "DQN", "--envs", _MINATAR5_PARTIAL]),
                     ("partial/vs_greedy", ["--baseline", "Greedy-DQN", "--no-plots", "--envs", _MINATAR5_PARTIAL])],
    "minatar_s4_2m": [("", []), ("vs_nn_a3c", ["--baseline", "NN-A3C", "--no-plots"])],
}  # fmt: skip
"""The committed folders with runs, and how their reports were made."""
SWEEP = ["sweep", "docs/results/minatar_s4_2m", "docs/results/sweep_s2", "docs/results/sweep_s3", "docs/results/sweep_s6",
         "--model", "SA3C", "--baseline", "A3C-LSTM"]  # fmt: skip
"""``docs/results/sweep``'s command (its README), without ``--out``."""


def _same(committed: Path, fresh: Path) -> bool:
    a, b = committed.read_bytes(), fresh.read_bytes()
    if committed.suffix == ".md":
        a, b = (b"\n".join(x for x in t.split(b"\n") if not x.startswith(b"Code: ")) for t in (a, b))
    return a == b


def compare(out: Path, committed: Path) -> list[str]:
    """The files of ``out`` that differ from (or are missing in) ``committed``, and the committed
    report files (Markdown, CSV, PNG directly in it) that ``out`` lacks."""
    wrong = [str(committed / f.name) for f in sorted(out.iterdir()) if f.is_file() and not (committed / f.name).exists()]
    wrong += [str(committed / f.name) for f in sorted(out.iterdir()) if f.is_file() and (committed / f.name).exists()
              and not _same(committed / f.name, f)]  # fmt: skip
    made = {f.name for f in out.iterdir()}
    wrong += [f"{committed / n} (not made)" for n in sorted(p.name for p in committed.iterdir()
              if p.suffix in (".md", ".csv", ".png") and p.name != "README.md") if n not in made]  # fmt: skip
    return wrong


def rereport(folder: str, scratch: Path) -> list[str]:
    """Re-reports ``docs/results/<folder>`` (or the sweep page) into ``scratch``; the files that differ."""
    wrong: list[str] = []
    if folder == "sweep":
        out = scratch / "sweep"
        subprocess.run([sys.executable, "-m", "saac.bench", *SWEEP, "--out", str(out)], cwd=ROOT, check=True,
                       capture_output=True)  # fmt: skip
        return compare(out, ROOT / "docs/results/sweep")
    for sub, args in COMMANDS[folder]:
        out = scratch / folder / sub
        src = f"docs/results/{folder}"
        subprocess.run([sys.executable, "-m", "saac.bench", "report", src, "--out", str(out), *args], cwd=ROOT, check=True,
                       capture_output=True)  # fmt: skip
        wrong += compare(out, ROOT / src / sub)
    return wrong


def main(folders: list[str]) -> int:
    wrong: list[str] = []
    with tempfile.TemporaryDirectory() as d:
        for folder in folders or [*COMMANDS, "sweep"]:
            found = rereport(folder, Path(d))
            print(f"{folder}: {'the same' if not found else f'{len(found)} file(s) differ'}", flush=True)
            wrong += found
    for w in wrong:
        print(f"  differs: {w}")
    return 1 if wrong else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
