"""The paper's numbers side by side with ours: ``propfail paper [--markdown] [--out PATH]``
(or ``python -m propfail.paper``).

Prints eqs. (50)-(53) (one lost, rho = 0.5), the minima of Fig. 3, (57)-(59) (two lost),
(62)-(64) (three lost), controllability per case, and the LQR gains of each case (continuous and
ZOH-discrete at 1 kHz), all for the Hummingbird of Section V-A with the stated parameters (no
tuning), and writes the Fig. 3 plot (angular velocity, primary axis, forces, radius vs rho).
"""

from __future__ import annotations

import math
import os
import sys
from typing import Callable, Sequence

import numpy as np

from . import analysis as an
from ._arguments import OneLineParser, output_path
from ._core import Vehicle

ONE, TWO, THREE = (4,), (2, 4), (2, 3, 4)

# Rows: (quantity, printed value or None, ours, note)
Row = tuple[str, str, str, str]


def _f(x: float, digits: int) -> str:
    return f"{x:.{digits}f}"


def _vec(x: Sequence[float], digits: int) -> str:
    return "(" + ", ".join(_f(float(v), digits) for v in x) + ")"


def _dev(ours: float, printed: float) -> str:
    if printed == 0:
        return ""
    return f"{100.0 * (ours - printed) / abs(printed):+.1f} %"


def _golden(fn: Callable[[float], float], lo: float, hi: float, tol: float = 1e-6) -> float:
    g = (math.sqrt(5.0) - 1.0) / 2.0
    a, b = lo, hi
    c, d = b - g * (b - a), a + g * (b - a)
    fc, fd = fn(c), fn(d)
    while b - a > tol:
        if fc < fd:
            b, d, fd = d, c, fc
            c = b - g * (b - a)
            fc = fn(c)
        else:
            a, c, fc = c, d, fd
            d = a + g * (b - a)
            fd = fn(d)
    return 0.5 * (a + b)


def fig3_minima(v: Vehicle) -> dict[str, float]:
    """Minima over rho in [0, 2) of |omega| and of f1 (grid, then golden section)."""
    rhos = np.linspace(0.0, 1.99, 200)
    sw = an.rho_sweep(v, rhos, ONE)
    w = np.array([s.omega_norm if s else np.inf for s in sw])
    f = np.array([s.forces[0] if s else np.inf for s in sw])
    out = {}
    for key, arr, get in (("omega", w, lambda s: s.omega_norm), ("f1", f, lambda s: float(s.forces[0]))):
        k = int(np.argmin(arr))
        lo, hi = rhos[max(k - 1, 0)], rhos[min(k + 1, len(rhos) - 1)]
        r = _golden(lambda x: get(an.periodic_solution(v, ONE, x)), lo, hi)
        out[f"{key}_rho"] = r
        out[f"{key}_min"] = get(an.periodic_solution(v, ONE, r))
    return out


def periodic_rows(v: Vehicle) -> list[Row]:
    rows: list[Row] = []
    s = an.periodic_solution(v, ONE, 0.5)
    rows += [
        ("(50) f1 = f3 [N], one lost, rho = 0.5", "2.05", _f(s.forces[0], 3), _dev(s.forces[0], 2.05)),
        ("(50) f2 [N] (printed as 'f3', erratum 2)", "1.02", _f(s.forces[1], 3), _dev(s.forces[1], 1.02)),
        ("(51) omega_body [rad/s]", "(0, 5.69, 18.89)", _vec(s.omega_body, 2),
         f"q {_dev(s.omega_body[1], 5.69)}, r {_dev(s.omega_body[2], 18.89)}"),
        ("(52) n", "(0, 0.289, 0.958)", _vec(s.primary_axis, 3),
         f"n_y {_dev(s.primary_axis[1], 0.289)}, n_z {_dev(s.primary_axis[2], 0.958)}"),
        ("(53) R_ps [mm]", "8", _f(1e3 * s.radius, 1), "printed to 1 digit"),
        ("one lost: total thrust [N], period [s]", "-", f"{s.total_thrust:.3f}, {s.period:.3f}", ""),
    ]
    m = fig3_minima(v)
    rows += [
        ("Fig. 3: min |omega| [rad/s]", "19.0", _f(m["omega_min"], 2), _dev(m["omega_min"], 19.0)),
        ("Fig. 3: rho at min |omega|", "0.655", _f(m["omega_rho"], 3), "shallow minimum"),
        ("Fig. 3: min f1 on [0, 2] [N]", "2.04", _f(m["f1_min"], 3), _dev(m["f1_min"], 2.04)),
        ("Fig. 3: rho at min f1", "0.563", _f(m["f1_rho"], 3), "shallow minimum"),
    ]
    s = an.periodic_solution(v, TWO)
    rows += [
        ("(57) f1 = f3 [N], two lost", "2.45", _f(s.forces[0], 2), "closed form (22)"),
        ("(58) omega_1 = omega_3 [rad/s]", "-619", _f(s.propeller_speeds[0], 0), ""),
        ("(59) omega_body [rad/s]", "(0, 0, 30.1)", _vec(s.omega_body, 1), ""),
    ]
    s = an.periodic_solution(v, THREE)
    rows += [
        ("(62) f1 [N], three lost", "5.37", _f(s.forces[0], 2), f"within [0.2, 3.8] N: {s.within_limits}"),
        ("(62) omega_1 [rad/s]", "-915", _f(s.propeller_speeds[0], 0), ""),
        ("(63) omega_body [rad/s]", "(14.7, 0, 33.0)", _vec(s.omega_body, 1), ""),
        ("(64) n", "(0.41, 0, 0.91)", _vec(s.primary_axis, 2), f"R_ps = {1e3 * s.radius:.1f} mm"),
    ]
    s1, s2 = an.periodic_solution(v, ONE, 0.5), an.periodic_solution(v, TWO)
    p1, p2 = float(np.sum(s1.forces ** 1.5)), float(np.sum(s2.forces ** 1.5))
    rows += [
        ("V-G: total thrust, two lost vs one lost [N]", "'significantly less'",
         f"{s2.total_thrust:.3f} vs {s1.total_thrust:.3f}", f"{_dev(s2.total_thrust, s1.total_thrust)} (erratum 9)"),
        ("V-G: sum f^1.5 (ideal induced power), two vs one lost", "'more efficient'",
         f"{p2:.3f} vs {p1:.3f} N^1.5", "favours three propellers"),
    ]
    return rows


def control_rows(v: Vehicle) -> list[Row]:
    rows: list[Row] = []
    for name, lost in (("one lost", ONE), ("two lost", TWO), ("three lost", THREE)):
        s = an.periodic_solution(v, lost)
        A, B = an.reduced_attitude_model(v, s)
        Ae, Be = an.extended_model(v, A, B)
        c = an.uncontrollable_conditions(v, s)
        rank = an.controllability_rank(A, B)
        rank_e = an.controllability_rank(Ae, Be)
        if c.inputs == 2:
            cond = f"l != 0, n_z = {c.n_z:.3f} != 0"
        else:
            cond = (f"(37) = {c.determinant_37:.3e}; I_xx^B a = {c.condition_a_zero:.2e}, "
                    f"I_xx^B (a + r) = {c.condition_a_plus_r_zero:.2e} kg m^2/s")
        rows.append((f"{name}: rank C (paper model) / extended", "full (controllable)",
                     f"{rank}/4, {rank_e}/{Ae.shape[0]}", cond))
        rows.append((f"{name}: a-bar [rad/s] corrected (printed (28))", "-",
                     f"{c.a_bar:.3f} ({c.a_bar_as_printed:.3f})", "erratum 3"))
        if name != "two lost":
            d = an.model_difference(v, s)
            rows.append((f"{name}: exact Jacobian vs paper A, B", "-",
                         f"A {100 * d.a_max_entry_relative:.1f} %, B {100 * d.b_max_entry_relative:.1f} %",
                         "largest change of one entry, relative to the exact entry"))
        else:
            d = an.model_difference(v, s)
            rows.append((f"{name}: exact Jacobian vs paper A, B", "-",
                         f"A {d.a_relative:.1e}, B {d.b_relative:.1e}", "paper model exact here"))
    return rows


def gain_rows(v: Vehicle) -> list[Row]:
    rows: list[Row] = []
    for name, lost in (("one lost (V-D)", ONE), ("two lost (V-E)", TWO), ("three lost (V-F)", THREE)):
        dc = an.paper_design(v, lost)
        dd = an.paper_design(v, lost, dt=an.PAPER_CONTROL_DT)
        de = an.paper_design(v, lost, exact=True)
        Kc, Kd = dc.lqr.K, dd.lqr.K
        for i in range(Kc.shape[0]):
            rows.append((f"{name}: K row {i + 1}, continuous", "not printed", _vec(Kc[i], 3),
                         "state (p, q, n_x, n_y, motor)"))
            rows.append((f"{name}: K row {i + 1}, discrete 1 kHz", "not printed", _vec(Kd[i], 3), ""))
        rel = np.linalg.norm(Kd - Kc) / np.linalg.norm(Kc)
        rel_e = np.linalg.norm(de.lqr.K - Kc) / np.linalg.norm(Kc)
        lam = dc.lqr.closed_loop_eigenvalues
        rows.append((f"{name}: |K_d - K_c| / |K_c|; exact-model K", "-", f"{100 * rel:.1f} %; {100 * rel_e:.1f} %",
                     f"slowest closed-loop Re = {max(lam.real):.2f} 1/s"))
    return rows


def all_rows(v: Vehicle) -> list[tuple[str, list[Row]]]:
    return [
        ("Periodic solutions (Section III, V-D/E/F)", periodic_rows(v)),
        ("Controllability (Section IV)", control_rows(v)),
        ("LQR gains (extended system, paper costs; u = -K x)", gain_rows(v)),
    ]


def print_table(sections: list[tuple[str, list[Row]]], markdown: bool, file=None) -> None:
    head = ("quantity", "paper", "ours", "note")
    for title, rows in sections:
        if markdown:
            print(f"\n### {title}\n", file=file)
            print("| " + " | ".join(head) + " |", file=file)
            print("|" + "---|" * len(head), file=file)
            for r in rows:
                print("| " + " | ".join(x.replace("|", "\\|") for x in r) + " |", file=file)
        else:
            w = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(head)]
            print(f"\n{title}", file=file)
            print("  ".join(h.ljust(w[i]) for i, h in enumerate(head)), file=file)
            print("  ".join("-" * w[i] for i in range(len(head))), file=file)
            for r in rows:
                print("  ".join(x.ljust(w[i]) for i, x in enumerate(r)), file=file)


def plot_fig3(v: Vehicle, out: str, title: str | None = None, force_max: float = 8.0) -> bool:
    """Writes the Fig. 3 plot to `out` (`title`; forces shown up to `force_max` N); False (with a
    message) if matplotlib is missing."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is not installed: skipping the Fig. 3 plot", file=sys.stderr)
        return False
    rhos = np.concatenate([np.linspace(0.0, 1.995, 400), np.linspace(2.005, 4.0, 400)])
    sw = an.rho_sweep(v, rhos, ONE)

    def col(get: Callable[[an.PeriodicSolution], float]) -> np.ndarray:
        return np.array([get(s) if s is not None else np.nan for s in sw])

    # A NaN at rho = 2 breaks the lines at the discontinuity.
    k = int(np.searchsorted(rhos, 2.0))
    x = np.insert(rhos, k, 2.0)

    def gap(y: np.ndarray) -> np.ndarray:
        return np.insert(y, k, np.nan)

    fig, ax = plt.subplots(4, 1, figsize=(7, 10), sharex=True)
    for lab, get in (("p", lambda s: s.omega_body[0]), ("q", lambda s: s.omega_body[1]),
                     ("r", lambda s: s.omega_body[2]), ("|omega|", lambda s: s.omega_norm)):
        ax[0].plot(x, gap(col(get)), label=lab)
    ax[0].set_ylabel("angular velocity [rad/s]")
    ax[0].set_ylim(-60, 60)
    for lab, i in (("n_x", 0), ("n_y", 1), ("n_z", 2)):
        ax[1].plot(x, gap(col(lambda s, i=i: s.primary_axis[i])), label=lab)
    ax[1].set_ylabel("primary axis n")
    ax[1].set_ylim(-1.05, 1.05)
    ax[2].plot(x, gap(col(lambda s: s.forces[0])), label="f1 = f3")
    ax[2].plot(x, gap(col(lambda s: s.forces[1])), label="f2")
    ax[2].axhspan(v.f_min, v.f_max, color="0.9", label="[f_min, f_max]")
    ax[2].set_ylabel("force [N]")
    ax[2].set_ylim(0, force_max)
    ax[3].plot(x, gap(col(lambda s: 1e3 * s.radius)), label="R_ps")
    ax[3].set_ylabel("radius [mm]")
    ax[3].set_ylim(0, 30)
    ax[3].set_xlabel("rho = f2 / f1")
    for a in ax:
        a.axvline(2.0, color="k", lw=0.8, ls="--")
        a.axvline(0.5, color="0.5", lw=0.8, ls=":")
        a.grid(True, alpha=0.3)
        a.legend(loc="upper right", fontsize=8)
    ax[0].set_title(title or "Fig. 3: periodic solution with propeller 4 lost (f1 = f3), stated parameters")
    fig.tight_layout()
    os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return True


#: The plot formats `--out` takes (by suffix; matplotlib's savefig picks the format from it).
PLOT_SUFFIXES = (".png", ".pdf", ".svg", ".jpg", ".jpeg", ".eps", ".ps", ".tif", ".tiff", ".webp")


def main(argv: Sequence[str] | None = None, prog: str | None = None) -> int:
    ap = OneLineParser(prog=prog or "python -m propfail.paper", description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=os.path.join("figures", "fig3_rho_sweep.png"),
                    help=f"path of the Fig. 3 plot, one of {', '.join(PLOT_SUFFIXES)} (default: %(default)s, relative to the "
                         "current folder)")
    ap.add_argument("--markdown", action="store_true", help="print the tables as markdown (for RESULTS.md)")
    ap.add_argument("--no-plot", action="store_true", help="do not write the plot")
    args = ap.parse_args(argv)
    if not args.no_plot:
        try:
            output_path("--out", args.out, folder=False, suffixes=PLOT_SUFFIXES)
        except ValueError as e:
            ap.error(str(e))
    v = Vehicle.paper() if hasattr(Vehicle, "paper") else Vehicle()
    print_table(all_rows(v), args.markdown)
    if not args.no_plot and plot_fig3(v, args.out):
        print(f"\nwrote {os.path.abspath(args.out)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
