#!/usr/bin/env bash
# The release wheel works outside the repository: it is small (no copy of libtorch or CUDA inside), its
# extension finds libtorch in the installed torch package through its rpath, and a fresh venv that installs
# it (dependencies from pip's cache or the index) makes saac/Seaquest-v0.
#
#   make wheel-check                                  # builds target/wheels/saac-*.whl, then runs this on it
#   tests/packaging/check_wheel.sh WHEEL [--source]   # --source: also `pip install .` into a fresh venv
#                                                     # (pip's isolated build, its own cargo target dir)
# Env: PYTHON (a Python 3 for the venvs, default .venv/bin/python), MAX_WHEEL_MB (default 50).
set -euo pipefail
WHEEL=$(realpath "${1:?usage: check_wheel.sh WHEEL [--source]}")
FROM_SOURCE=0
[[ ${2:-} == --source ]] && FROM_SOURCE=1
cd "$(dirname "$0")/../.."
ROOT=$PWD
PYTHON=${PYTHON:-$ROOT/.venv/bin/python}
MAX_WHEEL_MB=${MAX_WHEEL_MB:-50}

WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
t0=$SECONDS
step() { echo "== [$((SECONDS - t0))s] $*"; }

VERSION=$("$PYTHON" -c 'import tomllib; print(tomllib.load(open("Cargo.toml", "rb"))["workspace"]["package"]["version"])')

step "$(basename "$WHEEL"): size, bundled libraries, rpath"
"$PYTHON" - "$WHEEL" "$VERSION" "$MAX_WHEEL_MB" "$WORK/ext" <<'EOF'
import os, re, subprocess, sys, zipfile

wheel, version, max_mb, out = sys.argv[1], sys.argv[2], float(sys.argv[3]), sys.argv[4]
size_mb = os.path.getsize(wheel) / 2**20
assert wheel.split("/")[-1].startswith(f"saac-{version}-"), f"{wheel} is not saac {version} (Cargo.toml)"
assert size_mb < max_mb, f"wheel is {size_mb:.1f} MB (limit {max_mb:.0f} MB): did auditwheel repair copy libtorch into it?"
names = zipfile.ZipFile(wheel).namelist()
libs = [n for n in names if re.search(r"\.so(\.|$)", n)]
assert len(libs) == 1 and re.fullmatch(r"saac/_core\..*\.so", libs[0]), f"expected only saac/_core*.so, found {libs}"
bundled = [n for n in names if re.search(r"libtorch|libc10|nvidia|\.libs/", n)]
assert not bundled, f"torch libraries bundled into the wheel: {bundled[:5]}"
ymls = {n.split("/")[-1] for n in names if n.startswith("saac/hyperparams/") and n.endswith(".yml")}
assert {"saac_a2c.yml", "recurrent_a2c.yml", "saac_acer.yml"} <= ymls, f"saac.zoo's hyperparameter files missing from the wheel: {sorted(ymls)}"
ext = zipfile.ZipFile(wheel).extract(libs[0], out)
dynamic = subprocess.run(["readelf", "-d", ext], check=True, capture_output=True, text=True).stdout
paths = [p for line in dynamic.splitlines() if "RUNPATH" in line or "RPATH" in line for p in line.split("[")[1].rstrip("]").split(":")]
assert "$ORIGIN/../torch/lib" in paths, f"no $ORIGIN/../torch/lib in the extension's rpath: {paths}"
assert all(p.startswith("$ORIGIN") for p in paths), f"the extension's rpath names build-machine directories: {paths}"
print(f"{size_mb:.1f} MB, one extension, rpath {':'.join(paths)}")
EOF

# Runs in a fresh venv from outside the checkout, so only the installed package can be imported.
check_installed() {
    local venv=$1
    (cd "$WORK" && "$venv/bin/python" - "$VERSION" <<'EOF'
import importlib.util, pathlib, sys, sysconfig

version = sys.argv[1]
# The extension alone, before anything imported torch: libtorch must come from its rpath.
ext = next((pathlib.Path(sysconfig.get_paths()["platlib"]) / "saac").glob("_core*.so"))
spec = importlib.util.spec_from_file_location("saac._core", ext)
spec.loader.exec_module(importlib.util.module_from_spec(spec))
assert "torch" not in sys.modules

import gymnasium as gym
import saac

assert pathlib.Path(saac.__file__).is_relative_to(sys.prefix), f"imported {saac.__file__}, not the installed package"
assert saac.__version__ == version, (saac.__version__, version)
obs, _ = gym.make("saac/Seaquest-v0").reset(seed=0)
assert obs.shape == (3, 80, 80), obs.shape
print(f"saac {saac.__version__} from {pathlib.Path(saac.__file__).parent}: saac/Seaquest-v0 obs {obs.shape}")
EOF
    )
}

step "fresh venv: pip install the wheel"
"$PYTHON" -m venv "$WORK/venv-wheel"
"$WORK/venv-wheel/bin/python" -m pip install --quiet --disable-pip-version-check "$WHEEL"
check_installed "$WORK/venv-wheel"
rm -rf "$WORK/venv-wheel"

if ((FROM_SOURCE)); then
    # pip's isolated build: torch and maturin from [build-system] requires, LIBTORCH_USE_PYTORCH from
    # .cargo/config.toml; its own cargo target directory, so that the venv's build stays fresh.
    step "fresh venv: pip install . (isolated build)"
    "$PYTHON" -m venv "$WORK/venv-src"
    (
        source "$WORK/venv-src/bin/activate"
        CARGO_TARGET_DIR="$WORK/target" python -m pip install --quiet --disable-pip-version-check "$ROOT"
    )
    check_installed "$WORK/venv-src"
fi
step "ok"
