"""Record profiles: bag size and recording speed per profile and MCAP chunk compression.

The default campaign (quadrotor hover, the four sensors at their default rates, three faults, the
reference autopilot flying closed loop) stretched to ``--duration`` s. The closed-loop flight is
flown once (``fly_campaign``) and handed to every recording pass (the runner's ``fly_campaign`` is
replaced by the cached result for the timed runs), so the figures are the recording pass alone:
messages built, encoded, compressed and written, ``metadata.yaml`` included. For each
``record:`` setting (``profile`` x ``truth_rate_hz`` x ``compression``) the best of ``--repeats``
runs is reported:

- bag size [MB] (the bag directory) and messages;
- record s: wall seconds of the recording pass; CPU s: its process CPU seconds (the steadier figure
  on a shared machine); MB/s: bag bytes over the wall seconds; x real time: simulated seconds per
  CPU second of the recording pass;
A warm-up recording (not timed) comes first.

- read s: ``hil_campaigns.bag.read_bag`` of the whole bag (every topic, raw CDR), best of the repeats.

The last line is ``BENCH_JSON {...}`` for bench/suite.py.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
for pkg in ("hil_common", "hil_dynamics", "hil_faults", "hil_sensors", "hil_adapter_bridge", "hil_autopilot", "hil_campaigns"):
    p = str(ROOT / "src" / pkg)
    if p not in sys.path:
        sys.path.insert(0, p)

from hil_campaigns import runner  # noqa: E402
from hil_campaigns.bag import read_bag  # noqa: E402
from hil_campaigns.campaign import load_campaign  # noqa: E402
from hil_campaigns.record_spec import RecordSpec  # noqa: E402
from hil_campaigns.runner import offline  # noqa: E402

SETTINGS = (
    RecordSpec("full", 0.0, "none"), RecordSpec("full", 0.0, "zstd"), RecordSpec("full", 0.0, "lz4"),
    RecordSpec("dataset", 0.0, "none"), RecordSpec("dataset", 0.0, "zstd"), RecordSpec("dataset", 0.0, "lz4"),
    RecordSpec("dataset", 100.0, "none"), RecordSpec("dataset", 100.0, "zstd"), RecordSpec("dataset", 100.0, "lz4"),
)


def _size(path: Path) -> int:
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file())


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=60.0, help="campaign length [s] (default 60)")
    ap.add_argument("--repeats", type=int, default=3, help="runs per setting, best reported (default 3)")
    args = ap.parse_args(argv)
    base = dataclasses.replace(load_campaign("default"), duration_s=float(args.duration))
    t0 = time.perf_counter()
    flown = offline.fly_campaign(base)
    fly_s = time.perf_counter() - t0
    offline.fly_campaign = lambda c, progress=None: flown  # type: ignore[assignment]  # the timed runs record only
    rows = []
    with tempfile.TemporaryDirectory(prefix="hil-bench-record-") as tmp:
        runner.run_campaign(base, Path(tmp) / "warm-up")  # imports, JIT, caches: not timed
        for k, rec in enumerate(SETTINGS):
            c = dataclasses.replace(base, record=rec)
            best: dict[str, float] = {}
            for r in range(args.repeats):
                out = Path(tmp) / f"{k}-{r}"
                c0 = time.process_time()
                res = runner.run_campaign(c, out)
                cpu_s = time.process_time() - c0
                record_s = res.wall_s - res.stages.get("closed loop", 0.0) - res.stages.get("campaign", 0.0)
                t1 = time.perf_counter()
                read_bag(res.bag_path)
                read_s = time.perf_counter() - t1
                size = _size(res.bag_path)
                best = {"record_s": min(record_s, best.get("record_s", record_s)),
                        "cpu_s": min(cpu_s, best.get("cpu_s", cpu_s)),
                        "read_s": min(read_s, best.get("read_s", read_s)), "bytes": size,
                        "messages": res.messages}
            truth = "every step" if not rec.truth_rate_hz else f"{rec.truth_rate_hz:g} Hz"
            rows.append({"profile": rec.profile, "truth": truth, "compression": rec.compression,
                         "mb": best["bytes"] / 1e6, "messages": best["messages"], "record_s": best["record_s"],
                         "cpu_s": best["cpu_s"], "mb_per_s": best["bytes"] / 1e6 / best["record_s"],
                         "sim_x": args.duration / best["cpu_s"], "read_s": best["read_s"]})
    full = rows[0]["mb"]
    print(f"default campaign, {args.duration:g} s closed loop (flight flown once in {fly_s:.1f} s, not counted); "
          f"best of {args.repeats}")
    print("| profile | truth | compression | bag [MB] | vs full | messages | record wall [s] | record CPU [s] | "
          "write [MB/s] | record [x real time, CPU] | read_bag [s] |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for row in rows:
        print(f"| {row['profile']} | {row['truth']} | {row['compression']} | {row['mb']:.1f} | "
              f"{row['mb'] / full:.2f} | {row['messages']} | {row['record_s']:.2f} | {row['cpu_s']:.2f} | {row['mb_per_s']:.0f} | "
              f"{row['sim_x']:.0f} | {row['read_s']:.2f} |")
    print("BENCH_JSON " + json.dumps({"bench": "record_profiles", "duration_s": args.duration, "rows": rows}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
