//! Section III-V analysis: periodic solutions, linearisation, controllability, LQR synthesis.
