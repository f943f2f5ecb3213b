# One place for the project's commands; the README's two commands are `make evaluate` and `make test`.
PYTHON ?= python3

.PHONY: setup setup-test evaluate test test-rust test-python bench paper

# Installs the package (Rust extension built by maturin, abi3) with every extra. torch comes
# with the train extra: pip skips it when this machine already has it.
setup:
	$(PYTHON) -m pip install -q -e ".[train,test]"

# Main job: LQR baseline vs the shipped learned policies on the fixed evaluation scenarios.
evaluate: setup
	$(PYTHON) training/evaluate.py

test: setup test-rust test-python

# Formatting and lints first: they fail in seconds, the tests take minutes.
test-rust:
	cargo fmt --all --check
	cargo clippy --workspace --all-targets -- -D warnings
	cargo test --workspace

# The stub is checked against the built module before the tests use it.
test-python:
	$(PYTHON) -m mypy.stubtest propfail._core
	$(PYTHON) -m pytest -q

bench: setup
	cargo bench -p propfail-core --bench step
	$(PYTHON) benchmarks/throughput.py

paper: setup
	$(PYTHON) -m propfail.paper
