"""Deprecated alias of `propfail.cli.animate` (where `propfail.render.animate` moved)."""

from propfail._alias import alias

alias(__name__, "propfail.cli.animate")
