"""``hil bag``: look after a bag on disk.

* ``hil bag repair BAG``: a bag whose writer was killed (SIGKILL, power loss, full disk) has chunks
  but no summary and no metadata.yaml; repair scans the MCAP record by record, keeps every whole
  chunk, drops the cut-off tail and writes the summary, the closing metadata and metadata.yaml, with
  the bag marked incomplete (``hil.incomplete``). A whole bag is left as it is.
* ``hil bag check BAG``: every topic's log times non-decreasing through the file (what strict MCAP
  readers require) and metadata.yaml's counts equal to the file's; exit 1 naming the first problem.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from hil_campaigns.cli import one_line
from hil_campaigns.errors import CampaignError

__all__ = ["check_bag", "main"]


def check_bag(path: Path) -> list[str]:
    """Problems of an MCAP bag: per-topic log-time order (file order), metadata.yaml counts vs the file."""
    import yaml

    from hil_campaigns.bag.storage_mcap import McapUnsupported, scan_mcap, topic_order_violations

    files = sorted(Path(path).glob("*.mcap"))
    if not files:
        raise CampaignError(f"bag: {path} holds no .mcap file")
    problems: list[str] = []
    for file in files:
        try:
            scan = scan_mcap(file)
            bad = topic_order_violations(file)
        except McapUnsupported as exc:
            raise CampaignError(f"bag: {exc}") from None
        for topic, (n, prev, t) in sorted(bad.items()):
            problems.append(f"{file.name}: {topic}: {n} messages logged before the previous one "
                            f"(first: {t} ns after {prev} ns)")
        if not scan.finished:
            problems.append(f"{file.name}: no summary/footer (a writer that did not close; `hil bag repair`)")
        meta = Path(path) / "metadata.yaml"
        if not meta.is_file():
            problems.append("no metadata.yaml")
            continue
        info = (yaml.safe_load(meta.read_text(encoding="utf-8")) or {}).get("rosbag2_bagfile_information", {})
        in_meta = {t["topic_metadata"]["name"]: int(t["message_count"]) for t in info.get("topics_with_message_count", [])}
        in_file = {scan.channels[c][0]: n for c, n in scan.counts.items() if c in scan.channels}
        for topic in sorted(set(in_meta) | set(in_file)):
            if in_meta.get(topic, 0) != in_file.get(topic, 0):
                problems.append(f"{topic}: metadata.yaml counts {in_meta.get(topic, 0)}, the file holds "
                                f"{in_file.get(topic, 0)}")
    return problems


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="hil bag", description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    rp = sub.add_parser("repair", help="rebuild the summary and metadata.yaml of a bag whose writer was killed")
    rp.add_argument("bag", type=Path, help="rosbag2 directory (holding one .mcap file)")
    cp = sub.add_parser("check", help="per-topic log-time order and metadata.yaml counts against the file")
    cp.add_argument("bag", type=Path, help="rosbag2 directory")
    args = ap.parse_args(list(argv) if argv is not None else None)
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
