# One entry point for every check. `make check` is the README's test command and what CI runs
# (`.ci/run`). On a fresh machine it needs only Rust, Python >= 3.11 with pip, and network
# access to PyPI and crates.io: it installs the package and its pinned test tools itself.
PYTHON ?= python3
PIP := $(PYTHON) -m pip
# Release everywhere: the extension, clippy and the Rust tests share one build of rapier2d.
CARGO_PROFILE := --release
# The optional extras installed with the package: CI adds `ray` (the Ray backend and its
# tests, about a gigabyte) and `parquet` (pyarrow: the Parquet export and its tests); without
# them their tests are skipped, with the reason shown.
EXTRAS ?= test

.PHONY: check parity install lint rust-lint rust-doc py-lint stubtest typecheck rust-test py-test fmt bench

check: parity install lint rust-test py-test

# The extension and the test build must resolve the same features, or rapier2d compiles twice.
parity:
	$(PYTHON) .ci/feature_parity.py

# Builds the extension (maturin, release, into ./target) and installs ibsr with its test tools
# (and the other EXTRAS).
install:
	$(PIP) install --quiet --disable-pip-version-check --root-user-action=ignore ".[$(EXTRAS)]"

lint: rust-lint rust-doc py-lint stubtest typecheck

rust-lint:
	cargo fmt --all -- --check
	cargo clippy --workspace --all-targets $(CARGO_PROFILE) -- -D warnings

# The crates' API documentation builds without a warning (broken or private links).
rust-doc:
	RUSTDOCFLAGS="-D warnings" cargo doc --no-deps -p ibsr-core -p ibsr-sim $(CARGO_PROFILE)

py-lint:
	$(PYTHON) -m ruff check python tests benches .ci
	$(PYTHON) -m ruff format --check python tests benches .ci

# The typed stubs must match the compiled module exactly.
stubtest:
	$(PYTHON) -m mypy.stubtest ibsr._core --allowlist .ci/stubtest-allowlist.txt

# The whole package type-checks against the stubs.
typecheck:
	$(PYTHON) -m mypy python/ibsr

# --workspace includes ibsr-py (a library without Rust tests) so that features unify exactly
# as in the extension build above: the second build of rapier2d is then a no-op.
#
# The property tests (proptest) draw their cases from a fixed seed here, so that a CI run is
# repeatable and a failure is the same on the next run; `make rust-test PROPTEST_RNG_SEED=N`
# explores other cases (a plain `cargo test` draws a random seed each time).
PROPTEST_RNG_SEED ?= 20261216
rust-test:
	PROPTEST_RNG_SEED=$(PROPTEST_RNG_SEED) cargo test --workspace $(CARGO_PROFILE)

# pytest exits 5 when it collects nothing: make treats every non-zero exit as a failure, so
# an empty run is never green.
py-test:
	$(PYTHON) -m pytest -q

fmt:
	cargo fmt --all
	$(PYTHON) -m ruff format python tests benches .ci

bench:
	cargo bench
