"""One version and one torch pin: what the wheel says about itself agrees with the repository."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import saac

ROOT = Path(__file__).resolve().parents[2]


def _torch_pin(requirements: list[str]) -> str:
    pins = [r for r in requirements if re.match(r"torch\s*[=<>~!]", r)]
    assert len(pins) == 1, f"expected one torch requirement, got {pins}"
    return pins[0].replace(" ", "")


def test_version_is_the_cargo_workspace_version():
    cargo = tomllib.loads((ROOT / "Cargo.toml").read_text())
    assert saac.__version__ == cargo["workspace"]["package"]["version"]


def test_torch_pin_agrees_for_the_build_the_wheel_and_the_venv():
    # tch 0.27 is compiled against libtorch 2.15.0 and the wheel loads the installed torch's libtorch: all three must agree.
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text())
    venv = [line.split("#")[0].strip() for line in (ROOT / "requirements.txt").read_text().splitlines()]
    build = _torch_pin(pyproject["build-system"]["requires"])
    assert build == "torch==2.15.0"
    assert _torch_pin(pyproject["project"]["dependencies"]) == build
    assert _torch_pin([r for r in venv if r]) == build
