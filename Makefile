# One place for the project's commands; the README's two commands are `make evaluate` and `make test`.
PYTHON ?= python3

.PHONY: setup setup-evaluate setup-c evaluate test test-rust test-python bench paper

# Installs the package (Rust extension built by maturin, abi3) with every extra. torch comes
# with the train extra: pip skips it when this machine already has one (torch>=2.1); from the
# registry it brings the CUDA stack (a ~5.7 GB environment). pip shows its downloads; the Rust build is
# silent, so say how long it takes.
setup:
	@echo "setup: pip install -e \".[train,test]\" (the first time: downloads, incl. torch, and a release build of the Rust extension, ~3 minutes on 2 cores, silent)"
	$(PYTHON) -m pip install -e ".[train,test]"

# What the main job needs and no more: the package (the Rust extension built by maturin) and
# matplotlib for its plots. The shipped networks fly from their torch-free weights
# (network.npz), so no torch: a ~0.3 GB environment.
setup-evaluate:
	@echo "setup-evaluate: pip install -e \".[evaluate]\" (the first time: a release build of the Rust extension, ~3 minutes on 2 cores, silent)"
	$(PYTHON) -m pip install -e ".[evaluate]"

# Main job: LQR baseline vs the shipped learned policies on the fixed evaluation scenarios
# (`propfail evaluate`, the same as training/evaluate.py). Rewrites results/evaluation/ as
# committed; its wall-clock timings go to the git-ignored timings.json.
evaluate: setup-evaluate
	$(PYTHON) -m propfail evaluate --out results/evaluation

test: setup setup-c test-rust test-python

# The export's C is built under gcc and clang by the tests (tests/test_export.py): clang from
# Debian's packages where the machine has apt and root; without it the tests build with gcc alone.
setup-c:
	@command -v clang >/dev/null 2>&1 || { [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1 && \
	  (apt-get update -qq && apt-get install -y -qq clang) >/dev/null 2>&1 || true; }
	@command -v clang >/dev/null 2>&1 && echo "setup-c: $$(clang --version | head -1)" || echo "setup-c: no clang; the export's C is built with gcc only"

# Formatting and lints first: they fail in seconds, the tests take minutes.
test-rust:
	cargo fmt --all --check
	cargo clippy --workspace --all-targets -- -D warnings
	cargo test --workspace

# The stub is checked against the built module, and the import contracts (pyproject.toml) against
# the package, before the tests use them.
test-python:
	$(PYTHON) -m mypy.stubtest propfail._core
	lint-imports
	$(PYTHON) -m pytest -q

# The numba baseline of issue 14's comparison comes with the bench extra.
bench: setup
	$(PYTHON) -m pip install -e ".[train,test,bench]"
	cargo bench -p propfail-core --bench step
	OPENBLAS_NUM_THREADS=1 $(PYTHON) -m propfail bench --out target/bench/throughput.json

paper: setup
	$(PYTHON) -m propfail paper --out figures/fig3_rho_sweep.png
