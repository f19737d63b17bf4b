"""Checking a bag on disk: :func:`check_bag` (what ``hil bag check`` prints).

Every topic's log times non-decreasing through the MCAP file (what strict MCAP readers require), the
file finished (summary and footer), and ``metadata.yaml``'s per-topic counts equal to the file's.
"""

from __future__ import annotations

from pathlib import Path

from hil_campaigns.bag.metadata import read_metadata, single_mcap
from hil_campaigns.bag.storage_mcap import McapUnsupported, scan_mcap
from hil_campaigns.errors import CampaignError

__all__ = ["check_bag"]


def check_bag(path: str | Path) -> list[str]:
    """Problems of an MCAP bag (one line each, empty when there are none): per-topic log-time order
    (file order), a missing summary, metadata.yaml counts vs the file."""
    file = single_mcap(path)
    try:
        scan = scan_mcap(file)  # one pass over the file: chunks, counts and per-topic order
    except McapUnsupported as exc:
        raise CampaignError(f"bag: {exc}") from None
    problems = [f"{file.name}: {topic}: {n} messages logged before the previous one (first: {t} ns after {prev} ns)"
                for topic, (n, prev, t) in sorted(scan.order_violations().items())]
    if not scan.finished:
        problems.append(f"{file.name}: no summary/footer (a writer that did not close; `hil bag repair`)")
    if not (Path(path) / "metadata.yaml").is_file():
        return problems + ["no metadata.yaml"]
    info = read_metadata(path)
    in_meta = {t["topic_metadata"]["name"]: int(t["message_count"]) for t in info.get("topics_with_message_count", [])}
    in_file = {scan.channels[c][0]: n for c, n in scan.counts.items() if c in scan.channels}
    for topic in sorted(set(in_meta) | set(in_file)):
        if in_meta.get(topic, 0) != in_file.get(topic, 0):
            problems.append(f"{topic}: metadata.yaml counts {in_meta.get(topic, 0)}, the file holds "
                            f"{in_file.get(topic, 0)}")
    return problems
