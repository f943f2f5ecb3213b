"""Deprecated alias of `propfail.policies.spinup.detected` (where `propfail.policies.spinup_handover` moved)."""

from propfail._alias import alias

alias(__name__, "propfail.policies.spinup.detected")
