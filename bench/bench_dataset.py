"""Dataset export speed: ``hil dataset export`` of a real closed-loop sweep in each format.

The sweep (not timed): the default campaign (quadrotor hover, the four sensors at their default rates,
the reference autopilot flying, no twin) at ``--duration`` s with one accel-x bias at 5 s, its
magnitude over ``--runs`` values, recorded in the ``dataset`` profile (zstd chunks, truth at every
physics step), serial. Or ``--sweep-dir`` an existing sweep directory.

Each format is exported ``--repeats`` times (best reported, after one warm-up export): rows/s
(rows of every sensor table over the wall seconds), output MB/s (the files written over the
wall seconds), bag MB/s (the sweep's bags read over the wall seconds) and the CPU seconds.

The last line is ``BENCH_JSON {...}`` for bench/suite.py.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
for pkg in ("hil_common", "hil_dynamics", "hil_faults", "hil_sensors", "hil_adapter_bridge", "hil_autopilot", "hil_campaigns"):
    p = str(ROOT / "src" / pkg)
    if p not in sys.path:
        sys.path.insert(0, p)

from hil_campaigns.dataset import FORMATS, export_dataset  # noqa: E402
from hil_campaigns.sweep import load_sweep, read_index, run_sweep  # noqa: E402
from hil_campaigns.sweep.executors import SerialExecutor  # noqa: E402


def _make_sweep(tmp: Path, runs: int, duration_s: float) -> Path:
    (tmp / "base.yaml").write_text(
        f"base: {ROOT / 'config' / 'campaigns' / 'default.yaml'}\nname: bench_dataset\nduration_s: {duration_s}\n"
        "dut: {name: reference, twin: false}\nrecord: {profile: dataset, compression: zstd}\n"
        "faults:\n  - {fault_id: accel-bias-x, target: imu0, quantity: accel, axes: x, mode: bias, magnitude: 0.5,\n"
        "     onset_s: 5.0, duration_s: 4.0}\n")
    mags = ", ".join(f"{0.2 + 0.3 * k:g}" for k in range(runs))
    (tmp / "sweep.yaml").write_text(f"name: bench_dataset\nbase: base.yaml\nseed: 1\nparameters:\n"
                                    f"  faults.0.magnitude: [{mags}]\n")
    out = tmp / "sweep"
    res = run_sweep(load_sweep(tmp / "sweep.yaml"), out, SerialExecutor())
    if res.failed:
        raise SystemExit(f"bench_dataset: {res.failed} sweep runs failed")
    return out


def _bag_bytes(sweep: Path) -> int:
    return sum(f.stat().st_size for row in read_index(sweep) if row.get("bag_path")
               for f in (sweep / row["bag_path"]).iterdir())


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=4, help="cases in the sweep (default 4)")
    ap.add_argument("--duration", type=float, default=20.0, help="case length [s] (default 20)")
    ap.add_argument("--repeats", type=int, default=2, help="exports per format, best reported (default 2)")
    ap.add_argument("--sweep-dir", type=Path, default=None, help="export this sweep instead of running one")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="hil-bench-dataset-") as tmp_s:
        tmp = Path(tmp_s)
        sweep = args.sweep_dir or _make_sweep(tmp, args.runs, args.duration)
        bag_mb = _bag_bytes(sweep) / 1e6
        export_dataset(sweep, "parquet", tmp / "warm-up")
        rows_out = []
        for fmt in FORMATS:
            best: dict[str, float] = {}
            for r in range(args.repeats):
                dest = tmp / f"{fmt}-{r}"
                c0 = time.process_time()
                res = export_dataset(sweep, fmt, dest)
                cpu = time.process_time() - c0
                if not best or res.wall_s < best["wall_s"]:
                    best = {"wall_s": res.wall_s, "cpu_s": cpu, "rows": sum(v for k, v in res.rows.items() if k != "cases"),
                            "mb": res.bytes / 1e6, "cases": sum(res.splits.values())}
                shutil.rmtree(dest)
            rows_out.append({"format": fmt, **best, "rows_per_s": best["rows"] / best["wall_s"],
                             "out_mb_per_s": best["mb"] / best["wall_s"], "bag_mb_per_s": bag_mb / best["wall_s"]})
    n_cases = int(rows_out[0]["cases"])
    print(f"{n_cases} cases of {args.duration:g} s (dataset profile, zstd), {bag_mb:.1f} MB of bags; best of "
          f"{args.repeats}")
    print("| format | rows | out [MB] | wall [s] | CPU [s] | rows/s | out MB/s | bags read MB/s |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for r in rows_out:
        print(f"| {r['format']} | {int(r['rows'])} | {r['mb']:.1f} | {r['wall_s']:.2f} | {r['cpu_s']:.2f} | "
              f"{r['rows_per_s']:,.0f} | {r['out_mb_per_s']:.1f} | {r['bag_mb_per_s']:.1f} |")
    print("BENCH_JSON " + json.dumps({"bench": "dataset_export", "cases": n_cases, "bag_mb": bag_mb, "rows": rows_out}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
