"""The files of a sweep directory, and the digest that says a run's bag is still the one recorded.

``runs/<id>/campaign.yaml`` (the expanded campaign), ``runs/<id>/run.json`` (its manifest), the
bag under ``runs/<id>/out/``; every manifest and index is written atomically (temp file, rename).
:func:`bag_digest` is SHA-256 over a bag's relative file names and bytes (or only the sizes, for
``verify='quick'``) plus the message count of its ``metadata.yaml``.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path
from typing import Any

from hil_campaigns.bag.metadata import read_metadata
from hil_campaigns.errors import CampaignError

__all__ = ["CAMPAIGN_FILE", "MANIFEST", "bag_digest", "message_count", "run_dir_of", "write_atomic",
           "write_parquet_csv"]

MANIFEST = "run.json"
CAMPAIGN_FILE = "campaign.yaml"


def run_dir_of(out: Path, run_id: str) -> Path:
    return out / "runs" / run_id


def write_atomic(path: Path, data: bytes) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_bytes(data)
    os.replace(tmp, path)


def write_parquet_csv(table: Any, out: Path, stem: str) -> tuple[Path, Path]:
    """``<stem>.parquet`` and ``<stem>.csv`` of a pyarrow table in ``out``, each written atomically."""
    import pyarrow as pa
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq

    pq_path, csv_path = out / f"{stem}.parquet", out / f"{stem}.csv"
    tmp = out / f"{stem}.parquet.tmp"
    pq.write_table(table, tmp)
    os.replace(tmp, pq_path)
    sink = pa.BufferOutputStream()
    pacsv.write_csv(table, sink)
    write_atomic(csv_path, sink.getvalue().to_pybytes())
    return pq_path, csv_path


def bag_digest(bag: str | os.PathLike[str], *, checksum: bool = True) -> tuple[str, dict[str, int], int]:
    """(SHA-256 over the bag's files, sizes per file, message count from metadata.yaml or -1).

    ``bag`` is a rosbag2 directory (or a single file). The digest covers relative names and bytes;
    with ``checksum=False`` it is '' and the files are only stat'ed (``verify='quick'`` sweeps).
    """
    bag = Path(bag)
    files = sorted(p for p in bag.rglob("*") if p.is_file()) if bag.is_dir() else [bag]
    if not files:
        raise CampaignError(f"bag {bag}: no files", field="bag_path")
    h = hashlib.sha256()
    sizes: dict[str, int] = {}
    for p in files:
        rel = p.relative_to(bag).as_posix() if bag.is_dir() else p.name
        if not checksum:
            sizes[rel] = p.stat().st_size
            continue
        h.update(rel.encode() + b"\0")
        n = 0
        with p.open("rb") as fh:
            while chunk := fh.read(1 << 20):
                h.update(chunk)
                n += len(chunk)
        sizes[rel] = n
    return (h.hexdigest() if checksum else ""), sizes, message_count(bag)


def message_count(bag: Path) -> int:
    """The message count of ``metadata.yaml`` of the bag directory ``bag`` (or of a file's directory), -1
    when it cannot be read."""
    try:
        return int(read_metadata(bag if bag.is_dir() else bag.parent)["message_count"])
    except (CampaignError, KeyError, TypeError, ValueError):
        return -1
