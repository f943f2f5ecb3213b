"""Deprecated alias of `propfail.cli.evaluate` (where `propfail.training.evaluate_cli` moved)."""

from propfail._alias import alias

alias(__name__, "propfail.cli.evaluate")
