"""Deprecated alias of `propfail.envs.success` (where `propfail.training.metrics` moved)."""

from propfail._alias import alias

alias(__name__, "propfail.envs.success")
