"""A spin-up schedule with inertia bands (`SpinUpSchedule.inertia_bands`): the base
schedule, whose hover law switches to a band run's hover law for vehicles that read an inertia
ratio I_zz / I_xx below the band's bound (and not below the previous band's), at `ADAPT_S` into
the burst (RESULTS.md section 6). `--band` and `--below` pair up in order; `--band base` repeats
the base's hover law (a band in the middle), `--below inf` makes the last band open above.

    python training/experiments/spinup_inertia_band.py --base python/propfail/policies/shipped/LoseThree-v0 \
        --band runs/LoseThree-v0__cmaes_band__0 --below -0.5 --out runs/LoseThree-v0__inertia_band__0

The output is a policy folder (`propfail.load_policy(env_id, path)` loads it): the composed
`policy.json`, the last band run's record (`config.yml` with the composition added, `args.yml`,
`train_log.csv`, `summary.json`) and a `command.txt` with every band run's command and this one.
"""

from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path

import yaml

from propfail.policies.spinup.law import SpinUpSchedule


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--base", required=True, help="policy folder of the base schedule (its policy.json)")
    ap.add_argument("--band", action="append", required=True,
                    help="a cmaes run whose first regime's law flies the band, or 'base' (repeatable)")
    ap.add_argument("--below", type=float, action="append", required=True,
                    help="the band's bound on inertia_delta ((ratio - 1) / 0.1), one per --band")
    ap.add_argument("--out", required=True)
    args = ap.parse_args(argv)
    if len(args.band) != len(args.below):
        ap.error(f"--band and --below pair up: got {len(args.band)} and {len(args.below)}")
    runs = [Path(b) for b in args.band if b != "base"]
    if not runs:
        ap.error("--band: at least one must be a run (every 'base' would compose the base schedule again)")
    base = SpinUpSchedule.load(Path(args.base) / "policy.json")
    laws = [base.regimes[0][1] if b == "base" else SpinUpSchedule.load(Path(b) / "policy.json").regimes[0][1] for b in args.band]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    SpinUpSchedule(base.regimes, tuple(zip(args.below, laws))).save(out / "policy.json")
    last = runs[-1]
    for name in ("args.yml", "train_log.csv", "summary.json"):
        shutil.copy(last / name, out / name)
    config = yaml.safe_load((last / "config.yml").read_text())
    config["composed"] = {"base": args.base, "bands": [{"run": b, "below_inertia_delta": x} for b, x in zip(args.band, args.below)]}
    (out / "config.yml").write_text(yaml.safe_dump(config, sort_keys=False))
    me = "python training/experiments/spinup_inertia_band.py " + " ".join(argv if argv is not None else sys.argv[1:])
    commands = [(r / "command.txt").read_text().rstrip("\n") for r in runs]
    (out / "command.txt").write_text("\n".join([*commands, me]) + "\n")
    print(f"[band] {out}: {len(base.regimes)} regimes, bands below inertia_delta {args.below}")


if __name__ == "__main__":
    main()
