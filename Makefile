# The two README commands: `make demo` and `make test`. Each does all set-up on a fresh machine
# (a .venv in the repo, pinned packages, the Rust extension) and reuses what already matches.

PYTHON ?= python3
VENV := $(CURDIR)/.venv
BIN := $(VENV)/bin
DEPS_STAMP := $(VENV)/.deps-$(shell cat requirements.txt pyproject.toml | sha256sum | cut -c1-16)
TORCH_LIB = $(shell $(BIN)/python -c "import os, torch; print(os.path.join(os.path.dirname(torch.__file__), 'lib'))")

export LIBTORCH_USE_PYTORCH := 1
export VIRTUAL_ENV := $(VENV)
export PATH := $(BIN):$(PATH)

.PHONY: setup demo test test-rust test-python bench lint clean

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

test-python: setup
	python -m pytest -q tests

bench: setup
	python benchmarks/env_throughput.py
	python benchmarks/overhead.py
	python benchmarks/atari_throughput.py

clean:
	rm -rf target $(VENV)
