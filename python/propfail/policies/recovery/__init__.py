"""The baseline for the whole flight (docs/recovery-controller.md): `RecoveryController` flies
the healthy vehicle, detects and identifies a failure from the observation alone (`detector`),
and switches to the paper's LQR for the identified case (`controller`)."""

from __future__ import annotations

from .controller import DEFAULT_CASE_OPTIONS, HEALTHY, RECOVERING, RecoveryController

__all__ = ["RecoveryController", "HEALTHY", "RECOVERING", "DEFAULT_CASE_OPTIONS"]
