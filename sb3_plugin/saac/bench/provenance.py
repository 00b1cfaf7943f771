"""Which code a results folder's numbers came from: saac's version, its git commit and whether
the tree was dirty, recorded in ``config.json`` by every ``run`` call and named in every report."""

from __future__ import annotations

import functools
import importlib.metadata
import subprocess
from pathlib import Path
from typing import Any


class OtherCodeWarning(UserWarning):
    """A results folder is resumed or re-reported on other code than wrote it (or code that
    cannot be told apart from it: uncommitted changes, no git)."""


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


__all__ = ["OtherCodeWarning", "code_identity", "describe", "same_code"]
