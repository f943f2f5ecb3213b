"""The failure detector's pieces (docs/recovery-controller.md): the lost sets as bits, the
torque signature of each propeller, the controller's own motor model, and the identification of
a lost set from the residual torque an alarm summed. The core's `control/detector.rs` does the
same arithmetic per step, with `RecoveryController`'s memory; `motor_interval` gives it the
motor's constants as numpy computes them."""

from __future__ import annotations

import numpy as np

__all__ = ["SPIN", "SIGNATURES", "POPCOUNT", "FLOWN_SETS", "propellers", "is_paper_case", "flown_set", "candidates",
           "motor_interval", "motor_step", "identify"]

#: Spin sense of propellers 1..4 (1 and 3 negative).
SPIN = np.array([-1.0, 1.0, -1.0, 1.0])
#: Torque signature per N of thrust of propellers 1..4, in force units (tau_x / l, tau_y / l,
#: tau_z / kappa_tau): propeller i lost with thrust f_i leaves the residual -f_i SIGNATURES[i].
SIGNATURES = np.array([[0.0, -1.0, 1.0], [1.0, 0.0, -1.0], [0.0, 1.0, 1.0], [-1.0, 0.0, -1.0]])
#: Number of propellers in each lost set 0..15 (bit i: propeller i + 1).
POPCOUNT = np.array([bin(b).count("1") for b in range(16)])
#: The lost sets a recovery controller is designed for (one lost, two opposing, three lost), in
#: the core's order.
FLOWN_SETS = (0b0001, 0b0010, 0b0100, 0b1000, 0b0101, 0b1010, 0b1110, 0b1101, 0b1011, 0b0111)


def propellers(bits: int) -> tuple[int, ...]:
    """The propeller numbers (1..4) of a lost set's bits."""
    return tuple(i + 1 for i in range(4) if bits >> i & 1)


def is_paper_case(bits: int) -> bool:
    """One lost, two opposing, or three lost."""
    n = bin(bits).count("1")
    return n in (1, 3) or bits in (0b0101, 0b1010)


def flown_set(bits: int) -> int:
    """The lost set the controller flies for the lost set `bits`: itself when it is a paper case;
    an adjacent pair is flown as three lost (the lower-numbered remaining propeller off too)."""
    if is_paper_case(bits):
        return bits
    remaining = [i for i in range(4) if not bits >> i & 1]
    return bits | (1 << remaining[0])


def candidates(lost_bits: int) -> list[int]:
    """New lost sets (bits of the newly lost propellers) the identification considers."""
    if lost_bits == 0:
        return [1 << i for i in range(4)] + [0b0101, 0b1010] + [0b1111 ^ (1 << i) for i in range(4)]
    n = bin(lost_bits).count("1")
    if n >= 3:
        return []
    return [1 << i for i in range(4) if not lost_bits >> i & 1]


def motor_interval(sigma: float, duration: float) -> tuple[float, float, float]:
    """The first-order motor's response over `duration` s, (a, c1, c2) as `motor_step` uses
    them: a = exp(-duration / sigma), c1 = sigma / duration (1 - a), c2 = sigma / (2 duration)
    (1 - a^2); zeros where there is no lag or no interval."""
    if sigma <= 0 or duration <= 0:
        return (0.0, 0.0, 0.0)
    a = np.exp(-duration / sigma)
    return (float(a), float(sigma / duration * (1 - a)), float(sigma / (2 * duration) * (1 - a * a)))


def motor_step(kf: float, sigma: float, w0: np.ndarray, cmd: np.ndarray, duration: float) -> tuple[np.ndarray, np.ndarray]:
    """The nominal first-order motor (time constant `sigma` s, thrust `kf` w^2) from speeds w0
    under the constant force command `cmd` for `duration` s: (end speeds, mean thrust), exact."""
    wc = np.sqrt(np.maximum(cmd, 0.0) / kf)
    if sigma <= 0:
        return wc, kf * wc * wc
    a = np.exp(-duration / sigma)
    c1 = sigma / duration * (1 - a)
    c2 = sigma / (2 * duration) * (1 - a * a)
    d = w0 - wc
    return wc + d * a, kf * (wc * wc + 2 * wc * d * c1 + d * d * c2)


def identify(summed_residual: np.ndarray, summed_thrust: np.ndarray, lost_bits: int, max_misfit: float) -> int | None:
    """The newly lost set whose signature, scaled by the best alpha in [0, 1.5], best fits the
    residual summed over an alarm (force units, (3,)), given each propeller's summed predicted
    thrust (4,): its bits, or None where no candidate fits within the relative misfit `max_misfit`."""
    big_r = summed_residual
    nr = float(big_r @ big_r)
    best, best_err = None, np.inf
    for cand in candidates(lost_bits):
        idx = [i for i in range(4) if cand >> i & 1]
        s = -(summed_thrust[idx, None] * SIGNATURES[idx]).sum(0)
        ns = float(s @ s)
        if ns <= 0:
            continue
        alpha = min(max(float(big_r @ s) / ns, 0.0), 1.5)
        err = float(np.sum((big_r - alpha * s) ** 2)) / max(nr, 1e-12)
        if err < best_err - 1e-9:
            best, best_err = cand, err
    if best is None or np.sqrt(best_err) > max_misfit:
        return None
    return best
