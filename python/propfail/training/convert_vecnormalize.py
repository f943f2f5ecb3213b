"""Converts a policy folder's `vecnormalize.pkl` (SB3's pickled `VecNormalize`) into the
`vecnormalize.npz` that `propfail.load_policy` reads without pickle: the same float64 statistics,
bit for bit. Unpickling runs code from the file, so convert only pickles you trust (your own run
folders; the shipped ones were converted once, from the pickles training wrote).

    python -m propfail.training.convert_vecnormalize FOLDER [FOLDER ...] [--delete]

`--delete` removes each pickle once its .npz is written and checked (the shipped folders carry
no pickle).
"""

from __future__ import annotations

import argparse
import pickle
from pathlib import Path

import numpy as np

from ..policies.learned import NORM_FILE, NORM_PICKLE, norm_stats, read_norm_stats, save_norm_stats

__all__ = ["convert", "main"]


def convert(folder: str | Path, delete: bool = False, out: str | Path | None = None) -> Path:
    """Writes `folder/vecnormalize.npz` (or `out`) from the trusted `folder/vecnormalize.pkl`
    (this unpickles it), checks that it reads back to the same arrays, and with `delete` removes
    the pickle."""
    folder = Path(folder)
    with open(folder / NORM_PICKLE, "rb") as f:
        stats = norm_stats(pickle.load(f))
    out = save_norm_stats(folder / NORM_FILE if out is None else out, stats)
    back = read_norm_stats(out)
    for key, value in stats.items():
        if not (back[key].dtype == value.dtype and np.array_equal(back[key], value)):
            raise RuntimeError(f"{out}: {key} does not read back as written")
    if delete:
        (folder / NORM_PICKLE).unlink()
    return out


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m propfail.training.convert_vecnormalize", description=__doc__.split("\n\n")[0])
    parser.add_argument("folders", nargs="+", type=Path, help="policy or run folders holding vecnormalize.pkl")
    parser.add_argument("--delete", action="store_true", help="remove each vecnormalize.pkl once converted")
    args = parser.parse_args(argv)
    for folder in args.folders:
        print(convert(folder, delete=args.delete))


if __name__ == "__main__":
    main()
