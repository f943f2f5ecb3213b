"""Deprecated alias of `propfail.policies.spinup.law` (where `propfail.spinup` moved)."""

from propfail._alias import alias

alias(__name__, "propfail.policies.spinup.law")
