"""Issue 12: a spin-up schedule with an inertia band (`SpinUpSchedule.inertia_bands`): the base
schedule, whose hover law switches to a band run's hover law for vehicles that read an inertia
ratio I_zz / I_xx below the bound, at `ADAPT_S` into the burst (RESULTS.md section 6).

    python training/experiments/spinup_inertia_band.py --base python/propfail/policies/shipped/LoseThree-v0 \
        --band runs/LoseThree-v0__cmaes_band__0 --below -0.5 --out runs/LoseThree-v0__inertia_band__0

The output is a policy folder (`propfail.load_policy(env_id, path)` loads it): the composed
`policy.json`, the band run's record (its search is what was trained: `config.yml` with the
composition added, `args.yml`, `train_log.csv`, `summary.json`) and a `command.txt` with the band
run's command and this one.
"""

from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path

import yaml

from propfail.spinup import SpinUpSchedule


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--base", required=True, help="policy folder of the base schedule (its policy.json)")
    ap.add_argument("--band", required=True, help="a cmaes run whose first regime's law flies the band")
    ap.add_argument("--below", type=float, required=True, help="the band's bound on inertia_delta ((ratio - 1) / 0.1)")
    ap.add_argument("--out", required=True)
    args = ap.parse_args(argv)
    base = SpinUpSchedule.load(Path(args.base) / "policy.json")
    band = Path(args.band)
    law = SpinUpSchedule.load(band / "policy.json").regimes[0][1]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    SpinUpSchedule(base.regimes, ((args.below, law),)).save(out / "policy.json")
    for name in ("args.yml", "train_log.csv", "summary.json"):
        shutil.copy(band / name, out / name)
    config = yaml.safe_load((band / "config.yml").read_text())
    config["composed"] = {"base": args.base, "band": args.band, "below_inertia_delta": args.below}
    (out / "config.yml").write_text(yaml.safe_dump(config, sort_keys=False))
    me = "python training/experiments/spinup_inertia_band.py " + " ".join(argv if argv is not None else sys.argv[1:])
    (out / "command.txt").write_text((band / "command.txt").read_text().rstrip("\n") + "\n" + me + "\n")
    print(f"[band] {out}: {len(base.regimes)} regimes, band below inertia_delta {args.below}")


if __name__ == "__main__":
    main()
