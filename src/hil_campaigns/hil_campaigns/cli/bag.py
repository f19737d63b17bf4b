"""``hil bag``: look after a bag on disk.

* ``hil bag repair BAG``: a bag whose writer was killed (SIGKILL, power loss, full disk) has chunks
  but no summary and no metadata.yaml; repair scans the MCAP record by record, keeps every whole
  chunk, drops the cut-off tail and writes the summary, the closing metadata and metadata.yaml, with
  the bag marked incomplete (``hil.incomplete``). A whole bag is left as it is.
* ``hil bag check BAG``: every topic's log times non-decreasing through the file (what strict MCAP
  readers require) and metadata.yaml's counts equal to the file's; exit 1 naming the first problem
  (:func:`hil_campaigns.bag.check.check_bag`).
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
    ap = argparse.ArgumentParser(prog="hil bag", description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    rp = sub.add_parser("repair", help="rebuild the summary and metadata.yaml of a bag whose writer was killed")
    rp.add_argument("bag", type=Path, help="rosbag2 directory (holding one .mcap file)")
    cp = sub.add_parser("check", help="per-topic log-time order and metadata.yaml counts against the file")
    cp.add_argument("bag", type=Path, help="rosbag2 directory")
    args = ap.parse_args(list(argv) if argv is not None else None)
    from hil_campaigns.bag.check import check_bag
    from hil_campaigns.bag.writer import repair_bag

    try:
        if args.cmd == "repair":
            res = repair_bag(args.bag)
            if not res.repaired:
                print(f"hil bag repair: {args.bag} is whole ({res.messages} messages); nothing to do")
                return 0
            print(f"hil bag repair: {args.bag}: {res.messages} messages kept up to t = {res.t_reached_ns * 1e-9:.3f} s, "
                  f"{res.cut_bytes} bytes of a cut-off tail dropped; summary and metadata.yaml written, "
                  "marked incomplete")
            return 0
        problems = check_bag(args.bag)
    except (CampaignError, OSError) as exc:
        print(f"hil bag {args.cmd}: {one_line(str(exc))}", file=sys.stderr)
        return 2
    for line in problems:
        print(f"hil bag check: {args.bag}: {line}")
    if not problems:
        print(f"hil bag check: {args.bag}: ok")
    return 1 if problems else 0
