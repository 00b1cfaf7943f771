# The two README commands: `make demo` and `make test`. Each does all set-up on a fresh machine
# (a .venv in the repo, pinned packages, the Rust extension) and reuses what already matches.

PYTHON ?= python3
VENV := $(CURDIR)/.venv
BIN := $(VENV)/bin
DEPS_STAMP := $(VENV)/.deps-$(shell cat requirements.txt pyproject.toml | sha256sum | cut -c1-16)
TORCH_LIB = $(shell $(BIN)/python -c "import os, torch; print(os.path.join(os.path.dirname(torch.__file__), 'lib'))")

# LIBTORCH_USE_PYTORCH=1 (torch-sys takes libtorch from the venv's torch) is set for every cargo run in .cargo/config.toml.
export VIRTUAL_ENV := $(VENV)
export PATH := $(BIN):$(PATH)

.PHONY: setup demo test test-rust test-python bench lint docs wheel wheel-check clean

setup: $(DEPS_STAMP)
	maturin develop --release -q

$(DEPS_STAMP): requirements.txt pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -r requirements.txt
	rm -f $(VENV)/.deps-*
	touch $@

demo: setup
	python -m saac.bench demo --results results/demo

test: setup test-rust test-python

test-rust: setup
	LD_LIBRARY_PATH=$(TORCH_LIB) cargo test --release -p saac-core

# One pytest worker per core; the tests that start a Ray instance run on one of them, one at a time
# (xdist_group "ray", --dist loadgroup). PYTEST_WORKERS=0 runs them all in this process.
PYTEST_WORKERS ?= auto
test-python: setup
	python -m pytest -q -n $(PYTEST_WORKERS) --dist loadgroup --durations=25 tests

bench: setup
	python benchmarks/env_throughput.py
	python benchmarks/overhead.py
	python benchmarks/ddpg_overhead.py
	python benchmarks/dqn_overhead.py
	python benchmarks/optim_step.py
	python benchmarks/atari_throughput.py
	python benchmarks/minatar_throughput.py
	python benchmarks/acer_throughput.py

# Every check runs, so that one report shows all findings; the target fails if any did.
lint: setup
	@status=0; \
	ruff format --check || status=1; \
	ruff check || status=1; \
	mypy || status=1; \
	python -m mypy.stubtest saac._core --mypy-config-file pyproject.toml || status=1; \
	exit $$status

# The documentation site (mkdocs.yml, docs/) into site/, offline; --strict makes every warning an error.
docs: setup
	NO_MKDOCS_2_WARNING=1 mkdocs build --strict --site-dir site

# A wheel of a few MB for `pip install`: libtorch stays in the torch package (see [tool.maturin] in pyproject.toml).
# `maturin develop` writes this venv's absolute rpaths into cargo's copy of the extension (a hard link), so the
# extension is linked afresh (~20 s) rather than taken from setup's build.
wheel: setup
	cargo clean --release -p saac-py -q
	rm -f target/wheels/saac-*.whl
	maturin build --release -q -o target/wheels

# The wheel in a fresh venv: small, no bundled libtorch, its own rpath, imports and makes saac/Seaquest-v0.
wheel-check: wheel
	PYTHON=$(BIN)/python tests/packaging/check_wheel.sh target/wheels/saac-*.whl

clean:
	rm -rf target $(VENV)
