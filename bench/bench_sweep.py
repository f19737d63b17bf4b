"""Sweep throughput: offline campaign speed for one run, and aggregate speed with 1..N workers.

Runs the real offline runner (``hil_campaigns.runner.run_campaign``) through the sweep engine on the
default campaign stretched to ``--duration`` s (quadrotor, the four sensors at default rates, three
faults, an MCAP bag per run). Figures are simulated seconds per wall second:

- one run: a single run in this process (``--executor serial``), after a warm-up run (imports,
  numba JIT); the cold figure includes them;
- sweep: ``--runs`` runs (a grid over the accel bias magnitude: one flight, flown once per worker
  by the runner's truth cache) on a process pool of ``w`` workers for each ``w`` in ``--workers``; the pool
  is warmed (one short run per worker slot) before the clock starts, so the figure is the steady
  throughput. The sum of the runs' ``sim_s`` over the wall time of the batch is the aggregate.
  Each run's CPU time is reported too: on a shared machine it is the steadier figure (``sim s /
  CPU s`` of a run times the workers is what the pool reaches when it has the cores to itself);
- sweep with every run its own flight: the same grid with 1 m/s gusts, whose noise comes from each
  run's seed, so no two runs share a flight and every run pays ``simulate()``.

The one-run figure is a warm run of the flight the warm-up flew (a truth-cache hit); the cold
figure flies it.

``--closed-loop``: the RflyMAD-style sweep instead (``config/sweeps/rflymad_style.yaml``: the
reference autopilot flies each 60 s case, plus its fault-free twin for the run summary): ``--runs``
cases spread evenly over its 930 (every fault type, flight status and seed), on a 1-worker pool, a
2-worker pool and a 2-worker local Dask cluster (127.0.0.1), each warmed first (one 3 s case per
worker), each writing its figures to ``--json`` as it ends; aggregate real-time factor = the cases'
sim seconds over the batch's wall time, and the extrapolation to RflyMAD's 5,629 cases.
``--configs twin``: three cases of one task and seed in one process, the first flying the fault-free
twin, the others finding it cached (``runner.offline.fault_free_twin``).

The last line is ``BENCH_JSON {...}`` for bench/suite.py.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
for pkg in ("hil_common", "hil_dynamics", "hil_faults", "hil_sensors", "hil_adapter_bridge", "hil_autopilot", "hil_campaigns"):
    p = str(ROOT / "src" / pkg)
    if p not in sys.path:
        sys.path.insert(0, p)

from hil_campaigns.sweep import expand, load_sweep, load_sweep_text, run_sweep  # noqa: E402
from hil_campaigns.sweep.executors import DaskExecutor, LocalPoolExecutor, SerialExecutor  # noqa: E402

BASE = ROOT / "config" / "campaigns" / "default.yaml"


def sweep_file(directory: Path, name: str, runs: int, duration_s: float, seed: int, gust_mps: float = 0.0) -> Path:
    """A grid of ``runs`` points over the accel-bias magnitude of the default campaign. Without gusts
    every run flies the same flight (the runner's truth cache flies it once per worker); with
    ``gust_mps`` > 0 each run's own seed draws its own gusts, so every run flies anew."""
    text = (f"name: {name}\nbase: {BASE}\nseed: {seed}\nparameters:\n"
            f"  duration_s: [{duration_s}]\n"
            + (f"  wind.gust_std_mps: [{gust_mps}]\n" if gust_mps else "")
            + f"  faults[fault_id=accel-bias-x].magnitude: {{linspace: [0.2, 1.0, {runs}]}}\n")
    path = directory / f"{name}.yaml"
    path.write_text(text)
    return path


def batch(executor, directory: Path, name: str, runs: int, duration_s: float, seed: int, gust_mps: float = 0.0) -> dict:
    spec = load_sweep(sweep_file(directory, name, runs, duration_s, seed, gust_mps))
    t0 = time.perf_counter()
    result = run_sweep(spec, directory / name, executor, resume=False)
    wall = time.perf_counter() - t0
    if result.failed:
        errors = {m["error"] for m in result.manifests.values() if m.get("status") == "failed"}
        raise SystemExit(f"bench_sweep: {result.failed} of {runs} runs failed: {'; '.join(sorted(errors))[:2000]}")
    walls = [m["wall_s"] for m in result.manifests.values()]
    cpus = [m["cpu_s"] for m in result.manifests.values()]
    msgs = [m["message_count"] for m in result.manifests.values()]
    return {"runs": runs, "sim_s": result.sim_s_total, "wall_s": wall, "speed": result.sim_s_total / wall,
            "run_wall_s_mean": sum(walls) / len(walls), "run_cpu_s_mean": sum(cpus) / len(cpus),
            "cpu_speed": result.sim_s_total / sum(cpus), "messages_per_run": sum(msgs) / len(msgs)}


RFLYMAD = ROOT / "config" / "sweeps" / "rflymad_style.yaml"
RFLYMAD_CASES = 5629


def _cl_batch(executor, spec, out: Path, only: list[str]) -> dict:
    t0 = time.perf_counter()
    result = run_sweep(spec, out, executor, resume=False, only=only, force=True)
    wall = time.perf_counter() - t0
    done = [result.manifests[r] for r in only if r in result.manifests]
    ok = [m for m in done if m.get("status") == "ok"]
    if result.failed:
        errors = {m["error"] for m in done if m.get("status") == "failed"}
        print(f"bench_sweep: {result.failed} of {len(only)} cases failed: {'; '.join(sorted(errors))[:500]}")
    cpu = sum(m["cpu_s"] for m in ok)
    sim = sum(m["sim_s"] for m in ok)
    outcomes: dict[str, int] = {}
    for m in ok:
        o = (m.get("run_summary") or {}).get("outcome", "?")
        outcomes[o] = outcomes.get(o, 0) + 1
    return {"cases": len(only), "ok": len(ok), "sim_s": sim, "wall_s": wall, "speed": sim / wall,
            "cpu_speed": sim / cpu if cpu else float("nan"), "run_cpu_s_mean": cpu / max(len(ok), 1),
            "hours_for_rflymad": RFLYMAD_CASES * 60.0 / (sim / wall) / 3600.0, "outcomes": outcomes,
            "bag_mb_per_case": sum(sum(m.get("bag_sizes", {}).values()) for m in ok) / max(len(ok), 1) / 1e6}


def closed_loop(args, d: Path) -> dict:
    spec = load_sweep(RFLYMAD)
    plans = expand(spec)
    step = max(len(plans) // args.runs, 1)
    only = [plans[(i * step + i) % len(plans)].run_id for i in range(args.runs)]  # spread: types, statuses, seeds
    short = load_sweep_text(RFLYMAD.read_text().replace("duration_s: [60.0]", "duration_s: [3.0]").replace(
        "faults.0.onset_s: [20.0]", "faults.0.onset_s: [1.0]"), source=str(RFLYMAD), base_dir=RFLYMAD.parent)
    short_ids = [p.run_id for p in expand(short)]
    figures: dict = {"cases": args.runs, "duration_s": 60.0, "profile": "full (MCAP)", "configs": {}}
    configs = [("pool 2 workers", lambda: LocalPoolExecutor(workers=2), 2),
               ("dask local cluster, 2 workers", lambda: DaskExecutor(workers=2), 2),
               ("pool 1 worker", lambda: LocalPoolExecutor(workers=1), 1)]
    if args.configs and "twin" in args.configs:  # two cases sharing task and seed, one after the other, in one process
        same = [p for p in plans if p.replicate == 0 and p.params["task"]["type"] == "hover"][:3]
        ex = SerialExecutor()
        steps = []
        for i, plan in enumerate(same):
            res = _cl_batch(ex, spec, d / f"twin-{i}", [plan.run_id])
            steps.append(res)
            print(f"closed loop, serial, case {i + 1} of 3 sharing one fault-free twin: {res['run_cpu_s_mean']:.1f} s CPU "
                  f"({res['cpu_speed']:.2f}x per core){' (flies the twin)' if i == 0 else ' (twin cached)'}", flush=True)
        figures["twin_cache"] = {"first_cpu_s": steps[0]["run_cpu_s_mean"],
                                 "cached_cpu_s": sum(r["run_cpu_s_mean"] for r in steps[1:]) / 2}
    for name, make, w in configs:
        if args.configs and name.split()[0] + str(w) not in args.configs:
            continue
        ex = make()
        try:
            _cl_batch(ex, short, d / f"warm-{w}-{name[:4]}", short_ids[:w])
            res = _cl_batch(ex, spec, d / f"cl-{w}-{name[:4]}", only)
        finally:
            ex.close()
        res["workers"] = w
        figures["configs"][name] = res
        print(f"closed loop, {name}: {res['speed']:.2f}x real time aggregate ({res['ok']}/{res['cases']} cases x "
              f"60 s in {res['wall_s']:.0f} s; {res['run_cpu_s_mean']:.1f} s CPU per case = {res['cpu_speed']:.2f}x "
              f"per core; {res['bag_mb_per_case']:.0f} MB per bag; outcomes {res['outcomes']}); 5,629 cases "
              f"would take {res['hours_for_rflymad']:.1f} h", flush=True)
        try:
            figures["load_avg"] = os.getloadavg()[0]
        except OSError:
            pass
        if args.json:
            Path(args.json).write_text(json.dumps(figures, indent=1, sort_keys=True))
    return figures


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=60.0, help="simulated seconds per run (default 60)")
    ap.add_argument("--runs", type=int, default=6, help="runs per sweep batch (default 6)")
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2], help="pool sizes (default 1 2)")
    ap.add_argument("--target", type=float, default=1000.0, help="aggregate target, x real time (default 1000)")
    ap.add_argument("--closed-loop", action="store_true",
                    help="the RflyMAD-style closed-loop sweep on 1/2 workers and a 2-worker Dask cluster")
    ap.add_argument("--configs", nargs="*", help="closed loop: only these of pool2 dask2 pool1, and twin (3 cases "
                                                 "sharing one fault-free twin, serially)")
    ap.add_argument("--json", help="closed loop: write the figures here after each configuration")
    args = ap.parse_args(argv)
    if args.closed_loop:
        with tempfile.TemporaryDirectory(prefix="hil-bench-sweep-cl-") as tmp:
            figures = closed_loop(args, Path(tmp))
        print("BENCH_JSON " + json.dumps(figures, sort_keys=True))
        return 0
    figures = {"duration_s": args.duration}
    with tempfile.TemporaryDirectory(prefix="hil-bench-sweep-") as tmp:
        d = Path(tmp)
        serial = SerialExecutor()
        cold = batch(serial, d, "cold", 1, args.duration, 1)
        warm = batch(serial, d, "one", 1, args.duration, 2)
        figures["one_run"] = {"speed": warm["speed"], "cold_speed": cold["speed"], "wall_s": warm["wall_s"],
                              "cpu_speed": warm["cpu_speed"], "messages": warm["messages_per_run"]}
        print(f"offline campaign, one run ({args.duration:g} s, 4 sensors, 3 faults, MCAP): "
              f"{warm['speed']:.1f}x real time by wall clock, {warm['cpu_speed']:.1f}x by CPU time "
              f"({warm['wall_s']:.2f} s wall, {warm['messages_per_run']:.0f} messages; cold incl. imports/JIT "
              f"{cold['speed']:.1f}x)")
        figures["sweep"] = {}
        for w in args.workers:
            pool = LocalPoolExecutor(workers=w)
            try:
                batch(pool, d, f"warm{w}", 2 * w, 15.0, 3)  # the last default fault starts at 14 s
                res = batch(pool, d, f"pool{w}", args.runs, args.duration, 4)
            finally:
                pool.close()
            figures["sweep"][str(w)] = res
            print(f"sweep, {w} worker{'s' if w > 1 else ''}: {res['speed']:.1f}x real time aggregate "
                  f"({res['runs']} runs x {args.duration:g} s in {res['wall_s']:.2f} s; per run {res['run_wall_s_mean']:.2f} s "
                  f"wall, {res['run_cpu_s_mean']:.2f} s CPU = {res['cpu_speed']:.1f}x by CPU time)")
        w = max(args.workers)
        pool = LocalPoolExecutor(workers=w)
        try:  # every run its own flight (gusts from its seed): simulate() in every run
            batch(pool, d, f"gwarm{w}", w, 15.0, 5, gust_mps=1.0)
            res = batch(pool, d, f"gust{w}", args.runs, args.duration, 6, gust_mps=1.0)
        finally:
            pool.close()
        figures["sweep_own_flights"] = res
        print(f"sweep, {w} worker{'s' if w > 1 else ''}, every run its own flight (gusts 1 m/s from the run seed): "
              f"{res['speed']:.1f}x real time aggregate (per run {res['run_cpu_s_mean']:.2f} s CPU = "
              f"{res['cpu_speed']:.1f}x by CPU time)")
        ws = [str(w) for w in args.workers]
        if len(ws) >= 2:
            scale = figures["sweep"][ws[-1]]["speed"] / figures["sweep"][ws[0]]["speed"]
            figures["scaling"] = scale
            print(f"scaling {ws[-1]} vs {ws[0]} workers: {scale:.2f}x")
        best = max(v["speed"] for v in figures["sweep"].values())  # the fault sweep: one flight
        figures["target"] = args.target
        print(f"best aggregate {best:.1f}x = {best / args.target:.2f} of the {args.target:g}x target")
        try:
            load = os.getloadavg()[0]
            figures["load_avg"] = load
            print(f"load average while measuring: {load:.1f} on {os.cpu_count()} CPUs (a shared machine: "
                  "the CPU-time figures are the less noisy ones)")
        except OSError:
            pass
    print("BENCH_JSON " + json.dumps(figures, sort_keys=True))
    return 0


if __name__ == "__main__":
    sys.exit(main())
