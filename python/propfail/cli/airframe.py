"""`propfail airframe`: bring your own vehicle (docs/airframe.md).

    propfail airframe report FILE [--out DIR]     which failures it survives: report.json, report.md, fig3.png
    propfail airframe check FILE                  read the file and print the vehicle, or the one-line error
    propfail airframe fit FILE --out DIR          design, train and evaluate the controllers for the vehicle
        [--rounds N] [--num-envs N] [--epochs N] [--action-noise X] [--no-networks] [--spin-up-generations N] [--episodes N] [--selection-episodes N]

FILE is an airframe file (YAML, SI units, a source per value) or a preset's name (`paper`,
`crazyflie21`, `hummingbird`). A bad file (a missing field, a negative mass, an inertia against
the triangle inequality, a thrust limit below hover, an unknown key, a wrong unit): one line on
stderr naming the field, exit status 1, nothing written. `fit` (the `train` extra for its
networks) writes DIR only once all of it is done (docs/airframe.md, "Fitting").
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
from typing import Sequence

from .._airframe import AIRFRAMES, read_airframe
from .._arguments import guarded
from ..training.airframe import write_report
from ..training.airframe_fit import FitConfig, fit as fit_airframe

__all__ = ["main"]


def main(argv: Sequence[str] | None = None, prog: str = "propfail airframe") -> int:
    ap = argparse.ArgumentParser(prog=prog, description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="action", required=True)
    rep = sub.add_parser("report", help="the paper's analysis for each failure case")
    rep.add_argument("file", help=f"an airframe file or a preset: {', '.join(AIRFRAMES)}")
    rep.add_argument("--out", default=None, help="output folder (default: airframe_<name>; must not exist)")
    chk = sub.add_parser("check", help="read the file and print the vehicle it describes")
    chk.add_argument("file")
    fit = sub.add_parser("fit", help="design, train and evaluate the controllers for the vehicle")
    fit.add_argument("file", help=f"an airframe file or a preset: {', '.join(AIRFRAMES)}")
    fit.add_argument("--out", required=True, help="output folder (must not exist)")
    d = FitConfig()
    fit.add_argument("--rounds", type=int, default=None, help="DAgger rounds per network (default: the shipped recipe's)")
    fit.add_argument("--num-envs", type=int, default=None, help="DAgger envs per round (default: the shipped recipe's)")
    fit.add_argument("--epochs", type=int, default=d.epochs, help="DAgger training epochs per round (default: %(default)s)")
    fit.add_argument("--action-noise", type=float, default=None, help="DAgger's exploration noise on the action (default: the recipe's 0.1)")
    fit.add_argument("--no-networks", action="store_true", help="the baselines and the spin-up only (no torch needed)")
    fit.add_argument("--spin-up-generations", type=int, default=d.spin_up_generations,
                     help="CMA-ES generations per spin-up regime, 0: no search (default: %(default)s)")
    fit.add_argument("--episodes", type=int, default=d.episodes, help="evaluation episodes per row (default: %(default)s)")
    fit.add_argument("--selection-episodes", type=int, default=d.selection_episodes,
                     help="episodes per candidate of the RecoveryController's selection (default: %(default)s)")
    args = ap.parse_args(list(argv or []))

    def run() -> int:
        a = read_airframe(args.file)
        if args.action == "fit":
            cfg = FitConfig(rounds=args.rounds, num_envs=args.num_envs, epochs=args.epochs, action_noise=args.action_noise,
                            networks=not args.no_networks,
                            spin_up_generations=args.spin_up_generations, episodes=args.episodes,
                            selection_episodes=args.selection_episodes)
            fit_airframe(a, Path(args.out), cfg)
            print(args.out)
            return 0
        if args.action == "check":
            v = a.vehicle
            print(f"{a.name}: " + ", ".join(f"{k}={getattr(v, k)}" for k in v.FIELDS))
            print(f"thrust-to-weight {a.thrust_to_weight:.3f}; frame turned {a.frame_turn * 57.29577951308232:.1f} deg, "
                  f"rotors {list(a.rotor_order)} are the core's 1-4")
            return 0
        out = Path(args.out or f"airframe_{Path(os.fspath(args.file)).stem}")
        if out.exists():
            raise FileExistsError(f"--out: {out} exists (choose another folder)")
        r = write_report(a, out)
        for name, c in r["cases"].items():
            print(f"{name}: {'feasible' if c['feasible'] else 'not feasible'}" + ("" if c["feasible"] else f" ({c.get('reason', '')})"))
        print(out)
        return 0

    return guarded(run, prog)
