"""`propfail benchmark`: the benchmark protocol (docs/benchmark.md) run end to end, or one policy
scored by it.

    propfail benchmark --algo ppo --env-id propfail/LoseOne-v0 [--env-id ...] --seeds 5 --budget small
                       [--out sweeps/benchmark] [--address auto] [--cpus N]
    propfail benchmark score --policy PATH --env-id propfail/LoseOne-v0 [--out score.json]

The first trains `--algo` from scratch (its `benchmark_<algo>.yml`) for the protocol's budget
(`tiny` for a smoke test, `small` 1e6, `large` 1e7 env steps, or a number) on each task over
seeds 0..N-1, as Ray Tune trials (local by default, a cluster with `--address`), scores every
run by the protocol (100 episodes, seeds 20000 + i) and writes `scores.csv`, `scores.json`,
`table.md` (IQM and stratified-bootstrap 95 % interval, rliable), `curves.png` and
`intervals.png`. The second scores any policy folder `load_policy` takes.

Bad input (an unknown algorithm or task, a budget below 1 step, a path that is not a policy, an
output folder that exists): one line on stderr and exit status 1, before anything is trained or
written. Needs the `benchmark` extra (Ray Tune, rliable, SB3).
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
from typing import Sequence

from .._arguments import guarded
from ..envs.protocol import budget_steps, task_protocol
from ..policies import load_policy
from ..training.benchmark import hyperparams_file, run_benchmark, score_policy

__all__ = ["main", "build_parser"]

DEFAULT_OUT = os.path.join("sweeps", "benchmark")


def build_parser(prog: str, score: bool) -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog=prog, description=__doc__.splitlines()[0])
    ap.add_argument("--env-id", action="append", required=True, help="a task of the protocol (repeat for several)")
    if score:
        ap.add_argument("--policy", required=True, help="a policy folder (load_policy's path)")
        ap.add_argument("--out", default=None, help="also write the score as JSON here")
    else:
        ap.add_argument("--algo", required=True, help="ppo, sac, td3 or recurrentppo, trained from scratch")
        ap.add_argument("--seeds", type=int, default=5, help="runs per task: seeds 0..N-1 (default 5, the protocol's least)")
        ap.add_argument("--budget", default="small", help="tiny, small (1e6), large (1e7) or a number of env steps")
        ap.add_argument("--out", default=DEFAULT_OUT, help=f"output folder (default {DEFAULT_OUT}; must not exist)")
        ap.add_argument("--address", default=None, help="a Ray cluster to run the trials on (default: a local instance)")
        ap.add_argument("--cpus", type=int, default=None, help="CPUs of the local Ray instance (default all)")
    return ap


def _score(argv: list[str], prog: str) -> int:
    args = build_parser(prog + " score", score=True).parse_args(argv)

    def run() -> int:
        for e in args.env_id:
            task_protocol(e)
        if args.out is not None and Path(args.out).exists():
            raise FileExistsError(f"--out: {args.out} exists")
        results = [score_policy(e, load_policy(e, path=args.policy)) for e in args.env_id]
        for r in results:
            print(f"{r['env_id']}: score {r['score']:.3f} ({r['episodes']} episodes from seed {r['seed']})")
        if args.out is not None:
            Path(args.out).write_text(json.dumps({"policy": args.policy, "scores": results}, indent=1) + "\n")
            print(args.out)
        return 0

    return guarded(run, prog + " score")


def main(argv: Sequence[str] | None = None, prog: str = "propfail benchmark") -> int:
    argv = list(argv or [])
    if argv[:1] == ["score"]:
        return _score(argv[1:], prog)
    args = build_parser(prog, score=False).parse_args(argv)

    def run() -> int:
        hyperparams_file(args.algo)
        for e in args.env_id:
            task_protocol(e)
        budget_steps(args.budget)
        if not 1 <= args.seeds <= 1000:
            raise ValueError(f"--seeds: a number of runs in 1..1000, got {args.seeds}")
        if Path(args.out).exists():
            raise FileExistsError(f"--out: {args.out} exists (choose another folder)")
        written = run_benchmark(args.algo, args.env_id, list(range(args.seeds)), args.budget, args.out, address=args.address,
                                cpus=args.cpus)
        print((Path(args.out) / "table.md").read_text(), end="")
        for w in written:
            print(w)
        return 0

    return guarded(run, prog)
