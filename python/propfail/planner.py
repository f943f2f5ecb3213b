"""Deprecated alias of `propfail.policies.spinup.planner` (where `propfail.planner` moved)."""

from propfail._alias import alias

alias(__name__, "propfail.policies.spinup.planner")
