"""Every Python example in the README and on the documentation site runs as written.

Each page (``README.md`` and every ``*.md`` under ``docs/``, which mkdocs serves) runs in its own
subprocess: its ```` ```python ```` blocks one after another in one namespace, top to bottom, as a
reader pastes them into one session, in a fresh temporary folder (the files the examples write,
``runs/``, ``videos/``, ``results/``, land there).

Budgets: a block trains as written, but every ``learn(total_timesteps)`` it calls is capped at
``LEARN_CAP`` steps (the cap is applied where every SB3 and saac algorithm sets up ``learn``), so
the real algorithms, envs and loggers run, only for a few steps. torch runs on one thread (the
examples' nets are small). Nothing else is changed.

A block that is not meant to run here (it needs a cluster or a GPU, or it is a fragment) says so
on the page: its first line is a comment that starts with ``# not run:`` and gives the reason,
e.g. ``# not run: needs a Ray cluster``. Those blocks are skipped (they must still compile); every
other block runs.

One page by hand, from the repository root: ``python -P tests/test_docs.py docs/zoo.md`` (it runs in
the current folder; ``-P`` keeps ``tests/`` off ``sys.path``, where ``tests/packaging`` would hide the
``packaging`` distribution).
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LEARN_CAP = 256  # the most timesteps any learn() call of an example runs for
NOT_RUN = "# not run:"
PAGE_TIMEOUT_S = 240

# A fence opens at a line's start (or indented inside a list); its info string starts with the
# language, then optional attributes (mkdocs-material's title="..."). It closes at the same indent.
FENCE = re.compile(r"^(?P<indent>[ \t]*)```(?P<info>[^\n`]*)\n(?P<body>.*?)^(?P=indent)```[ \t]*$", re.S | re.M)


def pages() -> list[Path]:
    """The README and every page mkdocs builds (all Markdown under docs/)."""
    return [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]


def python_blocks(text: str) -> list[tuple[int, str]]:
    """The page's ```python blocks as (line of the block's first code line, code), in page order.
    Raises on a fence that names Python another way (```py, ``` python), so none escapes the test."""
    blocks = []
    for m in FENCE.finditer(text):
        lang = m["info"].strip().split(" ", 1)[0].lower()
        if lang in ("py", "python3", "pycon", "{.python}") or (lang == "" and m["info"].strip().lower().startswith("py")):
            line = text.count("\n", 0, m.start()) + 1
            raise ValueError(f"line {line}: write Python blocks as ```python (got ```{m['info'].strip()})")
        if lang != "python":
            continue
        indent = m["indent"]
        body = "".join(ln[len(indent) :] if ln.startswith(indent) else ln for ln in m["body"].splitlines(keepends=True))
        blocks.append((text.count("\n", 0, m.start()) + 2, body))
    return blocks


def skipped(code: str) -> bool:
    """Whether a block says it is not meant to run (first line ``# not run: <reason>``)."""
    first = code.lstrip("\n").split("\n", 1)[0].strip()
    if first.lower().startswith(NOT_RUN) and not first[len(NOT_RUN) :].strip():
        raise ValueError(f"{first!r}: say why the block is not run")
    return first.lower().startswith(NOT_RUN)


def cap_learn(cap: int) -> None:
    """Caps ``total_timesteps`` of every ``learn`` call: SB3's ``BaseAlgorithm._setup_learn`` is
    where each algorithm (SB3's and saac's, on- and off-policy, ACER) fixes the step budget that
    its training loop runs to, so it is capped there once."""
    from stable_baselines3.common.base_class import BaseAlgorithm

    setup = BaseAlgorithm._setup_learn

    def capped(self, total_timesteps, *args, **kwargs):
        return setup(self, min(int(total_timesteps), cap), *args, **kwargs)

    BaseAlgorithm._setup_learn = capped  # type: ignore[method-assign]


def run_page(page: Path, cap: int = LEARN_CAP) -> int:
    """Runs the page's blocks in order in one namespace; returns how many ran. A traceback names
    the page and the page's own line numbers."""
    import torch

    torch.set_num_threads(1)  # the examples' small nets: many times faster on one thread of a shared machine
    cap_learn(cap)
    namespace: dict[str, object] = {"__name__": "__main__"}
    ran = 0
    for line, code in python_blocks(page.read_text()):
        compiled = compile("\n" * (line - 1) + code, str(page), "exec")  # padded: the page's line numbers
        if skipped(code):
            continue
        exec(compiled, namespace)
        ran += 1
    return ran


PAGES = [pytest.param(p, id=str(p.relative_to(ROOT))) for p in pages() if python_blocks(p.read_text())]


@pytest.mark.parametrize("page", PAGES)
def test_page_examples_run_as_written(page, tmp_path):
    out = subprocess.run(
        [sys.executable, "-P", __file__, str(page)], cwd=tmp_path, capture_output=True, text=True, timeout=PAGE_TIMEOUT_S
    )
    assert out.returncode == 0, f"{page.relative_to(ROOT)}:\n{out.stderr[-4000:]}"
    ran = int(out.stdout.strip().splitlines()[-1].split()[0])
    runnable = sum(not skipped(code) for _, code in python_blocks(page.read_text()))
    assert ran == runnable > 0, out.stdout[-2000:]


def test_a_page_runs_top_to_bottom_in_one_namespace_capped_and_skipping_marked_blocks(tmp_path):
    page = tmp_path / "page.md"
    page.write_text(
        'Text.\n\n```python\nimport saac\n\nmodel = saac.A2C("A2C", "CartPole-v1", n_steps=8)\n```\n\n'
        "```sh\nexit 1\n```\n\n"
        "```python\n# not run: a fragment\nraise SystemExit(3)\n```\n\n"
        '- a list item\n\n    ```python\n    model.learn(100_000)\n    print("steps", model.num_timesteps)\n    ```\n'
    )
    out = subprocess.run([sys.executable, "-P", __file__, str(page)], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-3000:]
    steps = int(out.stdout.split("steps ", 1)[1].split()[0])
    assert LEARN_CAP <= steps < LEARN_CAP + 8, steps  # learn(100_000) stopped at the cap (one rollout of 8 past it at most)
    assert out.stdout.strip().endswith("2 block(s) ran")

    page.write_text("```python\nx = 1\n```\n\nline 5\n\n```python\nprint(x)\nundefined_name\n```\n")
    out = subprocess.run([sys.executable, "-P", __file__, str(page)], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert out.returncode != 0 and f'File "{page}", line 9' in out.stderr, out.stderr[-3000:]  # the page's own line


def test_the_live_tensorboard_page_names_every_probed_algorithm_and_its_probe_every_default():
    import saac
    from saac.callbacks import LiveProbeMixin

    probed = [c for c in (getattr(saac, n) for n in saac.__all__) if isinstance(c, type) and issubclass(c, LiveProbeMixin)]
    page = (ROOT / "docs/live-tensorboard.md").read_text()
    intro, defaults = page.split("\n\n", 2)[1], page.split("Defaults of `probe_every`:", 1)[1].split("\n\n", 1)[0]
    claimed = {name: int(n) for n, names in re.findall(r"(\d+) for ((?:`\w+`(?:,\s+|\s+and\s+)?)+)", defaults)
               for name in re.findall(r"`(\w+)`", names)}  # fmt: skip
    assert len(probed) >= 8
    for cls in probed:
        assert f"`saac.{cls.__name__}`" in intro, f"the page's opening list lacks saac.{cls.__name__}"
        assert claimed.get(cls.__name__) == cls.probe_every_default, (cls.__name__, claimed)


def test_pages_name_no_internal_issue_numbers():
    """Titles and links say what a study or change is; another project's thread (owner/repo#N) may be cited."""
    internal = re.compile(r"\bissues?\s+#?\d+|(?<![\w/.-])#\d+\b", re.I)
    found = [f"{p.relative_to(ROOT)}:{text.count(chr(10), 0, m.start()) + 1}: {m[0]}"
             for p in pages() for text in [p.read_text()] for m in internal.finditer(text)]  # fmt: skip
    assert not found, found


def test_the_cluster_pages_ray_commands_use_flags_the_installed_ray_has():
    """Shell blocks are not run, but the cluster page's `ray ...` lines must name real options."""
    import shutil

    ray_cli = shutil.which("ray", path=str(Path(sys.executable).parent)) or shutil.which("ray")
    assert ray_cli, "the ray CLI (saac[bench]) is not installed"
    page = (ROOT / "docs/cluster.md").read_text()
    commands = [ln.split("#", 1)[0].split() for m in FENCE.finditer(page) if m["info"].strip() in ("sh", "bash")
                for ln in m["body"].splitlines() if ln.startswith("ray ")]  # fmt: skip
    assert {c[1] for c in commands} >= {"start", "get-auth-token"}
    for sub in {c[1] for c in commands}:
        usage = subprocess.run([ray_cli, sub, "--help"], capture_output=True, text=True, timeout=120).stdout
        for flag in {w.split("=", 1)[0] for c in commands if c[1] == sub for w in c if w.startswith("--")}:
            assert re.search(rf"^\s+{re.escape(flag)}\b", usage, re.M), f"`ray {sub}` has no {flag}"


def test_every_python_fence_is_found_and_not_run_blocks_say_why():
    fenced = sum(len(python_blocks(p.read_text())) for p in pages())
    opened = sum(len(re.findall(r"^[ \t]*```python", p.read_text(), re.M)) for p in pages())
    assert fenced == opened > 0  # every ```python fence opens a block the test reads (none left unclosed)
    with pytest.raises(ValueError, match="say why"):
        skipped("# not run:\nimport saac\n")
    with pytest.raises(ValueError, match="write Python blocks as ```python"):
        python_blocks("text\n```py\nimport saac\n```\n")
    assert skipped("# not run: needs a Ray cluster\nimport ray\n") and not skipped("import saac\n# not run: late\n")


if __name__ == "__main__":
    if sys.path and Path(sys.path[0]).resolve() == Path(__file__).resolve().parent:
        sys.path.pop(0)  # run without -P: tests/packaging would hide the packaging distribution
    print(f"{run_page(Path(sys.argv[1]).resolve())} block(s) ran", flush=True)
