"""The benchmark suite: one command, every figure of the README performance table, in one run.

``bin/hil bench`` (scripts/bench.sh) runs this file. Each benchmark is a script in bench/ run as a
subprocess with a timeout (a crash or a hang of one does not stop the others); its output is kept
verbatim and its figures are collected (the packages' source directories are put first on
``PYTHONPATH``, so the figures are those of the working tree):

- bench_sweep.py (this suite's own): offline campaign speed of one run and sweep throughput with 1
  and 2 workers (simulated s per wall s), machine-readable through its ``BENCH_JSON`` line;
- the other packages' scripts when present (bench_campaign, bench_dynamics, bench_sensors,
  bench_gnss, bench_chips, bench_bridge, and any other bench/bench_*.py; bench_sensors a second time
  with ``--ros`` for the real-time ROS graph): ROS-graph loop rate and jitter, lockstep steps per
  second, bridge latency, chip emulator speed, ... Their own output format
  is not prescribed, so the lines that carry a figure (a number with a rate, latency or speed word)
  are quoted into the table; a ``BENCH_JSON {...}`` line, when a script prints one, is read exactly.

Ratios: each figure with a numeric target (the issues' targets) gets ``value / target`` (for
latencies ``target / value``: > 1 is better either way); with ``--baseline FILE`` (a previous
``--save FILE``) every numeric figure also gets ``value / baseline``. The table ends with the machine
(cores, CPU model, memory) so the lead can paste it into the README as is.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "bench"
PACKAGES = ("hil_dynamics", "hil_sensors", "hil_faults", "hil_adapter_bridge")


@dataclass(frozen=True)
class Bench:
    """One benchmark script, what it measures and the issue's target for its headline figure."""

    name: str
    script: str
    measures: str
    args: tuple[str, ...] = ()
    quick_args: tuple[str, ...] = ()
    target: str = ""
    focus: str = ""  # regex: quote only the output lines that match (when a script prints several parts)


# The order of the README table. Targets are the issues' (text only where no single figure applies).
BENCHES: tuple[Bench, ...] = (
    Bench("sweep", "bench_sweep.py", "offline campaign speed (one run) and sweep throughput, 1 and 2 workers",
          ("--duration", "60", "--runs", "6", "--workers", "1", "2"),
          ("--duration", "20", "--runs", "2", "--workers", "1", "2"), ">= 1000x aggregate, 2 workers"),
    Bench("campaign", "bench_campaign.py", "offline campaign, 60 s quadrotor, 4 sensors, 3 faults, MCAP; "
          "time per stage", target=">= 100x real time, one core"),
    Bench("dynamics", "bench_dynamics.py", "6DOF + controller at 1 kHz; lockstep / ROS-graph loop",
          target=">= 200x real time, one core"),
    Bench("sensors", "bench_sensors.py", "60 s of the four sensors at default rates, offline",
          target=">= 1000x real time"),
    Bench("sensors-ros", "bench_sensors.py", "the four sensor nodes over the ROS graph in real time: rate, lost "
          "samples, period jitter (needs rclpy: bin/hil bench)", ("--ros", "10", "--repeat", "1"),
          ("--ros", "3", "--repeat", "1"), focus=r"over ROS|\blost\b|\bp99\b"),
    Bench("gnss", "bench_gnss.py", "constellation GNSS fidelity"),
    Bench("chips", "bench_chips.py", "chip emulators, PX4 ICM-20689 read pattern + 3 chips",
          target=">= 20x real time"),
    Bench("bridge", "bench_bridge.py", "bridge latency (sample stamp -> datagram), sustained rate, "
          "MAVLink lockstep steps/s", target="p99 < 1 ms on loopback"),
)

# Words of a headline figure (speed, latency, rate), and weaker unit words used when none is found.
_STRONG = re.compile(
    r"\d(?:\.\d+)?\s*x\b|real[- ]?time|per wall s|\bp50\b|\bp9[059]\b|jitter|latency|steps ?/ ?s|steps per s"
    r"|per second|msgs?/s|samples?/s|us per|µs per", re.IGNORECASE)
_WEAK = re.compile(r"/s\b|\bHz\b|\d\s*us\b|µs|\d\s*ms\b", re.IGNORECASE)
_JSON_LINE = re.compile(r"^BENCH_JSON (\{.*\})\s*$", re.MULTILINE)


@dataclass
class Outcome:
    bench: Bench
    status: str  # ok | failed (rc N) | timeout | missing
    wall_s: float = 0.0
    output: str = ""
    figures: dict[str, Any] = field(default_factory=dict)


def machine() -> dict[str, Any]:
    """Cores, CPU model, memory, OS, Python, numpy and the git commit of this run."""
    info: dict[str, Any] = {"cores": os.cpu_count()}
    try:
        info["usable_cores"] = len(os.sched_getaffinity(0))
    except AttributeError:
        pass
    try:
        cpu = Path("/proc/cpuinfo").read_text()
        m = re.search(r"^model name\s*:\s*(.+)$", cpu, re.MULTILINE)
        info["cpu"] = m.group(1).strip() if m else platform.processor()
    except OSError:
        info["cpu"] = platform.processor() or "unknown"
    try:
        mem = Path("/proc/meminfo").read_text()
        m = re.search(r"^MemTotal:\s*(\d+) kB", mem, re.MULTILINE)
        info["memory_gib"] = round(int(m.group(1)) / 1048576, 1) if m else None
    except OSError:
        info["memory_gib"] = None
    info["os"] = f"{platform.system()} {platform.release()}"
    info["python"] = platform.python_version()
    try:
        import numpy

        info["numpy"] = numpy.__version__
    except ImportError:
        pass
    try:
        info["commit"] = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                                        text=True, timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        info["commit"] = ""
    return info


def run_bench(bench: Bench, timeout_s: float, quick: bool) -> Outcome:
    script = BENCH / bench.script
    if not script.is_file():
        return Outcome(bench, "missing")
    env = dict(os.environ)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env.setdefault("MPLBACKEND", "Agg")
    # figures of the working tree: the packages' sources first on the path, as pytest has them
    src = [str(ROOT / "src" / p) for p in PACKAGES]
    env["PYTHONPATH"] = os.pathsep.join(src + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
    cmd = [sys.executable, str(script), *(bench.quick_args if quick else bench.args)]
    t0 = time.perf_counter()
    try:
        proc = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=timeout_s)
    except subprocess.TimeoutExpired as exc:
        out = (exc.stdout or b"").decode() if isinstance(exc.stdout, bytes) else (exc.stdout or "")
        return Outcome(bench, f"timeout after {timeout_s:.0f} s", time.perf_counter() - t0, out)
    wall = time.perf_counter() - t0
    output = proc.stdout + (("\n[stderr]\n" + proc.stderr[-4000:]) if proc.returncode and proc.stderr else "")
    status = "ok" if proc.returncode == 0 else f"failed (exit {proc.returncode})"
    outcome = Outcome(bench, status, wall, output)
    for m in _JSON_LINE.finditer(proc.stdout):
        try:
            outcome.figures.update(json.loads(m.group(1)))
        except ValueError:
            pass
    return outcome


def figure_lines(output: str, limit: int = 8, focus: str = "") -> list[str]:
    """The lines of a script's output that state a figure (for scripts without BENCH_JSON): lines
    with a number and a speed/latency/rate word, else lines with a number and a unit, in order;
    with ``focus`` only the lines matching that regex."""
    strong: list[str] = []
    weak: list[str] = []
    for line in output.splitlines():
        if focus and not re.search(focus, line):
            continue
        s = line.strip().strip("|").strip()
        if not s or s.startswith(("BENCH_JSON", "[stderr]", "#", "Traceback")) or len(s) > 200:
            continue
        if not re.search(r"\d", s):
            continue
        s = re.sub(r"\s*\|\s*", " / ", s)
        if _STRONG.search(s):
            strong.append(s)
        elif _WEAK.search(s):
            weak.append(s)
    return (strong or weak)[:limit]


def failure_reason(output: str) -> str:
    """The last line of a failed script's stderr (usually the exception)."""
    _, _, err = output.partition("[stderr]\n")
    lines = [ln.strip() for ln in err.splitlines() if ln.strip()]
    return lines[-1][:160] if lines else ""


def _ratio(value: float, ref: float, lower_is_better: bool = False) -> str:
    if not ref or not value:
        return ""
    return f"{(ref / value if lower_is_better else value / ref):.2f}"


def sweep_rows(fig: dict[str, Any], baseline: dict[str, Any]) -> list[tuple[str, str, str, str, str]]:
    """(figure, value, target, ratio to target, ratio to baseline) rows of bench_sweep's figures."""
    rows = []
    dur = fig.get("duration_s", 60)
    one = fig.get("one_run", {})
    base_sweep = baseline.get("sweep", {})
    if one:
        rows.append((f"offline campaign speed, one run ({dur:g} s quadrotor, 4 sensors, 3 faults, MCAP bag)",
                     f"{one['speed']:.1f}x real time ({one.get('cpu_speed', float('nan')):.1f}x by CPU time; "
                     f"cold {one['cold_speed']:.1f}x)", ">= 100x",
                     _ratio(one["speed"], 100.0), _ratio(one["speed"], base_sweep.get("one_run", {}).get("speed", 0))))
    target = fig.get("target", 1000.0)
    for w, res in sorted(fig.get("sweep", {}).items(), key=lambda kv: int(kv[0])):
        prev = base_sweep.get("sweep", {}).get(w, {}).get("speed", 0)
        rows.append((f"sweep throughput, {w} worker{'s' if int(w) > 1 else ''} ({res['runs']} x {dur:g} s runs, bags)",
                     f"{res['speed']:.1f}x real time aggregate ({res.get('cpu_speed', float('nan')):.1f}x per run "
                     "by CPU time)", f">= {target:g}x" if int(w) >= 2 else "",
                     _ratio(res["speed"], target) if int(w) >= 2 else "", _ratio(res["speed"], prev)))
    if "scaling" in fig:
        rows.append(("sweep scaling, most vs fewest workers", f"{fig['scaling']:.2f}x", "", "",
                     _ratio(fig["scaling"], base_sweep.get("scaling", 0))))
    return rows


def markdown(outcomes: list[Outcome], info: dict[str, Any], baseline: dict[str, Any]) -> str:
    head = "| benchmark | figure | value | target | vs target | vs baseline |"
    lines = [head, "| --- | --- | --- | --- | --- | --- |"]
    for o in outcomes:
        b = o.bench
        if o.status != "ok" and not o.figures:
            why = failure_reason(o.output).replace("|", "/")
            lines.append(f"| {b.name} | {b.measures} | {o.status}{': ' + why if why else ''} | {b.target} | | |")
            continue
        if b.name == "sweep" and o.figures:
            for fig, value, target, vt, vb in sweep_rows(o.figures, baseline):
                lines.append(f"| {b.name} | {fig} | {value} | {target} | {vt} | {vb} |")
            continue
        found = figure_lines(o.output, focus=b.focus)
        if o.figures and not found:
            found = [f"{k} = {v}" for k, v in o.figures.items() if isinstance(v, int | float)][:8]
        if not found:
            lines.append(f"| {b.name} | {b.measures} | {o.status}; no figure line recognised (see output) | "
                         f"{b.target} | | |")
            continue
        for i, text in enumerate(found):
            lines.append(f"| {b.name} | {b.measures if i == 0 else ''} | {text.replace('|', '/')} | "
                         f"{b.target if i == 0 else ''} | | |")
    mem = f"{info.get('memory_gib')} GiB" if info.get("memory_gib") else "unknown memory"
    cores = info.get("usable_cores", info.get("cores"))
    lines += ["", f"Machine: {cores} cores ({info.get('cores')} online), {info.get('cpu')}, {mem}, "
                  f"{info.get('os')}, Python {info.get('python')}, numpy {info.get('numpy', '?')}; "
                  f"commit {info.get('commit') or '?'}; shared and noisy: compare ratios, not absolutes."]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="Run every benchmark script and print the README performance table.")
    ap.add_argument("--quick", action="store_true", help="shorter runs (a quick check, not the README figures)")
    ap.add_argument("--timeout", type=float, default=900.0, help="per-script timeout in s (default 900)")
    ap.add_argument("--only", nargs="+", metavar="NAME", help="run only these (sweep, campaign, dynamics, ...)")
    ap.add_argument("--baseline", type=Path, help="a previous --save file: adds value/baseline ratios")
    ap.add_argument("--save", type=Path, help="write the figures and the machine as JSON")
    ap.add_argument("--markdown", type=Path, help="also write the table to this file")
    ap.add_argument("--no-extra", action="store_true", help="skip bench/bench_*.py scripts not in the list")
    args = ap.parse_args(argv)
    benches = list(BENCHES)
    known = {b.script for b in benches}
    if not args.no_extra:
        benches += [Bench(p.stem.removeprefix("bench_"), p.name, f"{p.name} (extra)")
                    for p in sorted(BENCH.glob("bench_*.py")) if p.name not in known]
    if args.only:
        names = {b.name for b in benches}
        unknown = sorted(set(args.only) - names)
        if unknown:
            print(f"suite: unknown benchmark(s) {', '.join(unknown)}; allowed: {', '.join(sorted(names))}",
                  file=sys.stderr)
            return 2
        benches = [b for b in benches if b.name in args.only]
    baseline: dict[str, Any] = {}
    if args.baseline:
        try:
            baseline = json.loads(args.baseline.read_text()).get("figures", {})
        except (OSError, ValueError) as exc:
            print(f"suite: --baseline {args.baseline}: {exc}", file=sys.stderr)
            return 2
    info = machine()
    print(f"# hil-fault-lab benchmark suite ({'quick' if args.quick else 'full'}), "
          f"{info.get('usable_cores', info.get('cores'))} cores, {info.get('cpu')}\n", flush=True)
    outcomes = []
    for bench in benches:
        print(f"## {bench.name}: {bench.script} ({bench.measures})", flush=True)
        outcome = run_bench(bench, args.timeout, args.quick)
        outcomes.append(outcome)
        if outcome.status == "missing":
            print("not present (its package has not committed it yet)\n", flush=True)
            continue
        text = "\n".join(ln for ln in outcome.output.rstrip().splitlines() if not ln.startswith("BENCH_JSON"))
        print(f"{text}\n[{outcome.status}, {outcome.wall_s:.1f} s]\n", flush=True)
    table = markdown(outcomes, info, baseline)
    print("## README performance table\n")
    print(table)
    if args.markdown:
        args.markdown.write_text(table + "\n")
    if args.save:
        figures = {o.bench.name: o.figures or {"lines": figure_lines(o.output), "status": o.status}
                   for o in outcomes}
        args.save.write_text(json.dumps({"machine": info, "figures": figures}, indent=1, sort_keys=True) + "\n")
    return 0 if all(o.status in ("ok", "missing") for o in outcomes) else 1


if __name__ == "__main__":
    sys.exit(main())
