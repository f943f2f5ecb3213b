"""`propfail export`: a policy out of Python, as ONNX and dependency-free C99 (`propfail.export`).

    propfail export propfail/MidFlightOne-v0 --out DIR           the shipped learned policy
    propfail export propfail/LoseOne-v0 --kind lqr --out DIR     the paper's cascade for the id
    propfail export runs/my_run --out DIR [--force]              a policy folder

writes `policy.onnx`, `policy.h`, `policy.c`, `README.md` (inputs, outputs, rate, state, flash
and RAM, the policy's version and seed) and `export.json` to DIR. Bad input (an unknown id, a
folder that is not a policy, DIR existing without `--force`, a policy kind that cannot be
exported, such as the online planner): one line on stderr and exit status 1, nothing written.
Needs the `export` extra (onnx).
"""

from __future__ import annotations

import argparse
from typing import Sequence

from .._arguments import guarded
from ..export import KINDS, export

__all__ = ["main", "build_parser"]


def build_parser(prog: str) -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog=prog, description=__doc__.splitlines()[0])
    ap.add_argument("target", help="an env id (propfail/<Task>-v0: its shipped policy) or a policy folder")
    ap.add_argument("--out", required=True, help="the folder to write (must not exist, unless --force)")
    ap.add_argument("--kind", default=None, help=f"for an env id: {' or '.join(KINDS)} (default: learned, the shipped policy)")
    ap.add_argument("--force", action="store_true", help="replace --out if it exists")
    return ap


def main(argv: Sequence[str] | None = None, prog: str = "propfail export") -> int:
    args = build_parser(prog).parse_args(list(argv or []))

    def run() -> int:
        done = export(args.target, args.out, kind=args.kind, force=args.force)
        i = done.info
        print(f"{i['env_id']} ({i['kind']}): {i['flops_per_step']:,} FLOPs per step, state {i['state_size']} floats, "
              f"constants {i['bytes']['constants']:,} bytes")
        print(done.out)
        return 0

    return guarded(run, prog)
