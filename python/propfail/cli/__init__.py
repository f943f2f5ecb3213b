"""The `propfail` command (console script; `python -m propfail` is the same).

    propfail evaluate [--out results/evaluation] ...   LQR baseline vs the shipped learned policies
    propfail paper [--out figures/fig3_rho_sweep.png]   the paper's numbers next to ours, Fig. 3
    propfail animate ...                                an episode as an animation (render extra)
    propfail train [--out runs/...] ...                 train a policy (train extra)
    propfail sweep --out sweeps/NAME ...                seeds x hyperparameters on Ray Tune (sweep extra)
    propfail bench [--out throughput.json] ...          env throughput vs a numpy RK4
    propfail benchmark --algo ppo --env-id ID ...       the benchmark protocol: train, score, aggregate
    propfail export ID|FOLDER --out DIR                 a policy as ONNX and C99 (the export extra)
    propfail airframe report FILE [--out DIR]           what a vehicle of your own survives (the paper's analysis)

`propfail <command> --help` gives each command's arguments and its `--out` default (relative
to the current folder); every command prints where it wrote at the end. A command writes its
output beside its place and moves it there at the end, so a failed one leaves nothing behind.

Exit status: 0 done; 2 a bad argument (one line on stderr, `propfail <command>: error: ...`,
naming the flag and what it takes), checked before anything runs or is written; 1 a failed run
(one line the same way; PROPFAIL_TRACEBACK=1 shows the traceback instead); 130 interrupted.
"""

from __future__ import annotations

import sys
from typing import Callable, Sequence

from .. import paper
from .._arguments import describe, guarded
from .._benchmarks import load_bench
from .._version import __version__
from ..training import cli as train_cli, sweep
from . import airframe, animate, benchmark, evaluate, export

__all__ = ["COMMANDS", "main", "guarded", "describe"]

PROG = "propfail"


def _evaluate(argv: list[str], prog: str) -> int:
    return evaluate.main(argv, prog=prog)


def _paper(argv: list[str], prog: str) -> int:
    return paper.main(argv, prog=prog)


def _animate(argv: list[str], prog: str) -> int:
    rc = animate.main(argv, prog=prog)
    return rc if isinstance(rc, int) else 0


def _train(argv: list[str], prog: str) -> int:
    train_cli.main(argv, prog=prog)  # (prints the run folder last but --ship's line)
    return 0


def _sweep(argv: list[str], prog: str) -> int:
    sweep.main(argv, prog=prog)  # (prints the summary table's path; a failed trial raises)
    return 0


def _benchmark(argv: list[str], prog: str) -> int:
    return benchmark.main(argv, prog=prog)


def _export(argv: list[str], prog: str) -> int:
    return export.main(argv, prog=prog)


def _airframe(argv: list[str], prog: str) -> int:
    return airframe.main(argv, prog=prog)


def _bench(argv: list[str], prog: str) -> int:
    bench = load_bench()  # (an ImportError in a wheel: one line, exit status 1)
    return bench.main(argv, prog=prog, default_out="throughput.json")


#: name -> (one line for the overview, runner(argv, prog) -> exit status). No command's module
#: imports an extra before it runs, so `propfail --help` needs none of them.
COMMANDS: dict[str, tuple[str, Callable[[list[str], str], int]]] = {
    "evaluate": ("LQR baseline vs the shipped learned policies on the seeded scenarios (the main job)", _evaluate),
    "paper": ("the paper's numbers next to ours, and the Fig. 3 plot", _paper),
    "animate": ("an episode as an animation (propfail.render; the render extra)", _animate),
    "train": ("train a policy: PPO/SAC/TD3 (SB3) or the CMA-ES spin-up search (the train extra)", _train),
    "sweep": ("seeds x hyperparameters as Ray Tune trials of train, and their summary table (the sweep extra)", _sweep),
    "bench": ("throughput of the envs against a plain-numpy RK4", _bench),
    "benchmark": ("the benchmark protocol: train from scratch over seeds, score, IQM with intervals (the benchmark extra)",
                  _benchmark),
    "export": ("a policy as ONNX and dependency-free C99, for a flight computer (the export extra)", _export),
    "airframe": ("bring your own vehicle: an airframe file's feasibility per failure case (docs/airframe.md)", _airframe),
    # Further commands register here: name -> (summary, runner).
}


def usage() -> str:
    width = max(map(len, COMMANDS))
    lines = [f"usage: {PROG} <command> [--help] [arguments]", "", "commands:"]
    lines += [f"  {name:<{width}}  {summary}" for name, (summary, _) in COMMANDS.items()]
    lines += ["", f"`{PROG} <command> --help` lists a command's arguments, with its --out default.",
              "Shipped policies: the package's propfail/policies/shipped/; PROPFAIL_POLICIES=DIR overrides it."]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if not args or args[0] in ("-h", "--help", "help"):
        print(usage())
        if not args:
            print(f"{PROG}: error: no command given; one of: {', '.join(COMMANDS)}", file=sys.stderr)
        return 0 if args else 2
    if args[0] == "--version":
        print(f"{PROG} {__version__}")
        return 0
    name, rest = args[0], args[1:]
    if name not in COMMANDS:
        print(f"{PROG}: error: unknown command {name!r}; one of: {', '.join(COMMANDS)} ({PROG} --help says what each does)",
              file=sys.stderr)
        return 2
    # argparse's --help and usage errors leave through SystemExit (status 0 and 2).
    prog = f"{PROG} {name}"
    runner = COMMANDS[name][1]
    return guarded(lambda: runner(rest, prog), prog)

