# One entry point for every check. `make check` is the README's test command and what CI runs.
PYTHON ?= python3
PIP := $(PYTHON) -m pip

.PHONY: check install fmt lint rust-test py-test bench

check: install lint rust-test py-test

# Builds the extension (release) once and installs the package with its test tools.
install:
	$(PIP) install --quiet --upgrade ".[test]"

fmt:
	cargo fmt --all

lint:
	cargo fmt --all -- --check
	cargo clippy --workspace --all-targets --release -- -D warnings
	$(PYTHON) -m ruff check python tests benches
	$(PYTHON) -m ruff format --check python tests benches

# --release shares the rapier build with the extension that `install` just built.
rust-test:
	cargo test --release

# pytest exits 5 when it collects nothing: that is a failure here, never a pass.
py-test:
	$(PYTHON) -m pytest -q

bench:
	cargo bench
