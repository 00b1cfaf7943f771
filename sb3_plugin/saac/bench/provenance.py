"""Which code a results folder's numbers came from: saac's version, its git commit and whether
the tree was dirty, recorded in ``config.json`` by every ``run`` call and named in every report;
and which machine each run ran on (:func:`machine_identity`, in the run's ``state.json``): a
re-run is bit-identical on the same kind of CPU with the same libraries, and only statistically
equal elsewhere."""

from __future__ import annotations

import functools
import importlib.metadata
import platform
import subprocess
from collections.abc import Iterable
from pathlib import Path
from typing import Any


class OtherCodeWarning(UserWarning):
    """A results folder is resumed or re-reported on other code than wrote it (or code that
    cannot be told apart from it: uncommitted changes, no git)."""


class OtherMachineWarning(UserWarning):
    """A results folder's runs ran on different kinds of CPU, so re-running one of them on
    another machine does not give its numbers bit for bit (statistically, it does)."""


GIT_TIMEOUT_S = 10.0
"""How long a git query may take before the commit counts as unknown."""


def _git(cwd: Path, *args: str) -> str | None:
    try:
        out = subprocess.run(["git", *args], cwd=cwd, capture_output=True, text=True, timeout=GIT_TIMEOUT_S, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() if out.returncode == 0 else None


@functools.cache
def code_identity() -> dict[str, Any]:
    """``{"version", "commit", "dirty"}`` of the saac being run. ``commit`` (40 hex digits) and
    ``dirty`` (tracked or new files of the package, the Rust core or the build files differ from
    the commit) are None where saac does not run from a git checkout (installed from a wheel),
    or git is not there; nothing here raises."""
    try:
        version: str | None = importlib.metadata.version("saac")  # saac.__version__ is this
    except importlib.metadata.PackageNotFoundError:
        version = None
    package = Path(__file__).resolve().parents[1]  # the saac package
    commit = dirty = None
    # a checkout's own files only: a wheel installed into a venv inside a checkout is not that checkout's code
    if _git(package, "ls-files", "--error-unmatch", "__init__.py") is not None:
        commit = _git(package, "rev-parse", "HEAD")
        top = _git(package, "rev-parse", "--show-toplevel")
        if commit is not None and top is not None:
            paths = [str(package)] + [
                str(p) for p in (Path(top) / n for n in ("rust", "Cargo.toml", "pyproject.toml")) if p.exists()
            ]
            status = _git(Path(top), "status", "--porcelain", "--", *paths)
            dirty = None if status is None else bool(status)
    return {"version": version, "commit": commit, "dirty": dirty}


def describe(code: dict[str, Any] | None) -> str:
    """One phrase for a :func:`code_identity`: ``saac 0.1.0 at commit 1234abcd5678 (uncommitted changes)``."""
    if not code:
        return "code not recorded (written before saac recorded it)"
    text = f"saac {code.get('version') or '(version unknown)'}"
    if code.get("commit"):
        text += f" at commit {code['commit'][:12]}"
        if code.get("dirty"):
            text += " with uncommitted changes"
        elif code.get("dirty") is False:
            text += " (clean tree)"
    else:
        text += " (no git commit: installed without its repository)"
    return text


def same_code(a: dict[str, Any] | None, b: dict[str, Any] | None) -> bool:
    """Whether two identities name the same code (a dirty tree never matches for sure: it is
    compared by version and commit, and counts as the same only if neither is dirty)."""
    if not a or not b:
        return False
    return (a.get("version"), a.get("commit")) == (b.get("version"), b.get("commit")) and not (a.get("dirty") or b.get("dirty"))


CPUINFO = Path("/proc/cpuinfo")
"""Where Linux names the CPU model (its ``model name`` line)."""


@functools.cache
def cpu_model() -> str | None:
    """The CPU's model name: ``/proc/cpuinfo``'s ``model name`` where there is one (Linux), else
    ``platform.processor()``, else None."""
    try:
        with open(CPUINFO) as f:
            for line in f:
                key, sep, value = line.partition(":")
                if sep and key.strip() == "model name" and value.strip():
                    return value.strip()
    except OSError:
        pass
    return platform.processor() or None


def machine_identity() -> dict[str, Any]:
    """What a run's bits depend on besides the code and the seeds: ``{"cpu", "cpu_capability",
    "threads", "torch", "numpy", "python"}``: the CPU model (:func:`cpu_model`), the CPU kernels
    torch picked (``torch.backends.cpu.get_cpu_capability()``: ``AVX512``, ``AVX2``, ...), torch's
    intra-op threads now (``torch.get_num_threads()``) and the versions of torch, numpy and python."""
    import numpy as np
    import torch

    return {
        "cpu": cpu_model(),
        "cpu_capability": torch.backends.cpu.get_cpu_capability(),
        "threads": torch.get_num_threads(),
        "torch": torch.__version__,
        "numpy": np.__version__,
        "python": platform.python_version(),
    }


def cpu_kind(machine: dict[str, Any]) -> str | None:
    """The kind of CPU of a :func:`machine_identity`, ``<model> (<capability>)``; None where
    neither is recorded."""
    cpu, capability = machine.get("cpu"), machine.get("cpu_capability")
    if cpu is None and capability is None:
        return None
    return f"{cpu or 'unknown CPU'} ({capability or 'capability unknown'})"


def cpu_kinds(machines: Iterable[dict[str, Any]]) -> list[str]:
    """The distinct kinds of CPU of some machine identities, in order of first appearance (the
    unknown ones left out)."""
    kinds: list[str] = []
    for m in machines:
        kind = cpu_kind(m)
        if kind is not None and kind not in kinds:
            kinds.append(kind)
    return kinds


__all__ = [
    "OtherCodeWarning",
    "OtherMachineWarning",
    "code_identity",
    "cpu_kind",
    "cpu_kinds",
    "cpu_model",
    "describe",
    "machine_identity",
    "same_code",
]
