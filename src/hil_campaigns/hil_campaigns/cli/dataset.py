"""``hil dataset export SWEEP_DIR --format parquet|hdf5|csv [--out DIR] [--split 0.7,0.15,0.15] [--seed N]``.

A finished sweep -> one table per sensor instance (a row per sample: case id, split, time, per-sample
fault labels, the faulted channels, truth and DUT estimate aligned), the case index, the train /
validation / test split by case (stratified by fault type and flight status, seeded) and the dataset
card (:mod:`hil_campaigns.dataset`). Exit 0 written, 2 bad input (nothing written).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from hil_campaigns.cli import one_line
from hil_campaigns.errors import CampaignError

__all__ = ["main"]


def main(argv: Sequence[str] | None = None) -> int:
    from hil_campaigns.dataset import FORMATS, export_dataset
    from hil_campaigns.dataset.cases import parse_fractions

    ap = argparse.ArgumentParser(prog="hil dataset", description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    ep = sub.add_parser("export", help="a sweep directory -> sensor tables, case index, splits, dataset card")
    ep.add_argument("sweep_dir", type=Path, help="the sweep's output directory (holding index.parquet)")
    ep.add_argument("--format", choices=FORMATS, default="parquet", help="table format (default parquet)")
    ep.add_argument("--out", type=Path, default=None, help="output directory (default SWEEP_DIR/dataset-FORMAT)")
    ep.add_argument("--split", default="0.7,0.15,0.15", metavar="TRAIN,VAL,TEST",
                    help="case fractions of train, validation, test (default 0.7,0.15,0.15)")
    ep.add_argument("--seed", type=int, default=0, help="seed of the split (default 0)")
    ep.add_argument("--quiet", action="store_true", help="no progress output")
    args = ap.parse_args(list(argv) if argv is not None else None)

    def progress(done: int, total: int, case_id: str) -> None:
        print(f"\rhil dataset export: case {done}/{total} {case_id}", end="" if done < total else "\n", flush=True)

    try:
        fractions = parse_fractions(args.split)
        res = export_dataset(args.sweep_dir, args.format, args.out, fractions=fractions, seed=args.seed,
                             progress=None if args.quiet else progress)
    except (CampaignError, OSError) as exc:
        print(f"hil dataset {args.cmd}: {one_line(str(exc))}", file=sys.stderr)
        return 2
    rows = ", ".join(f"{k} {v}" for k, v in res.rows.items())
    split = ", ".join(f"{k} {v}" for k, v in res.splits.items())
    print(f"hil dataset export: {res.out}: {rows} rows; cases {split}; {res.skipped} runs left out; "
          f"{res.bytes / 1e6:.1f} MB in {res.wall_s:.1f} s")
    return 0
