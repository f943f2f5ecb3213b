"""Deprecated alias of `propfail._arguments` (where `propfail.policies.arguments` moved)."""

from propfail._alias import alias

alias(__name__, "propfail._arguments")
