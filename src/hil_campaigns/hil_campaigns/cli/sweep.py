"""``hil sweep``: expand a sweep file into many labelled runs on a process pool or a Dask cluster.

A thin shell over :mod:`hil_campaigns.sweep` and :mod:`hil_campaigns.sweep.executors`: parse arguments, print
progress (runs done/failed/skipped and ETA) on stderr, print a one-line summary on stdout. Exit code
0 when every run is ok, 1 when some failed, 2 for a bad sweep file or arguments, 130 on Ctrl-C.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hil_campaigns.cli import one_line
from hil_common.errors import HilError

__all__ = ["build_parser", "main"]


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="hil sweep",
        description="Expand a sweep file (a base campaign x a grid or random sample of parameters) into "
                    "runs: one bag per run plus index.parquet / index.csv. Re-running resumes: finished "
                    "runs whose bags verify are skipped.")
    p.add_argument("sweep", help="sweep file (YAML; see src/hil_faults/docs/sweeps.md)")
    p.add_argument("--out", help="output directory (default: runs/sweeps/<sweep name>)")
    p.add_argument("--executor", choices=("process", "dask", "serial"), default="process",
                   help="process: local process pool (default); dask: a Dask cluster (--address) or a local "
                        "one; serial: in this process")
    p.add_argument("--workers", type=int, help="worker processes (default: the usable cores; dask: for the "
                                               "local cluster only)")
    p.add_argument("--address", help="Dask scheduler address, e.g. tcp://host:8786 (with --executor dask)")
    p.add_argument("--bag-transfer", choices=("shared", "gather"),
                   help="dask: shared = workers write into --out (shared filesystem; default for a local "
                        "cluster); gather = bags come back through Dask (default with --address)")
    p.add_argument("--start-method", choices=("forkserver", "spawn"), default="forkserver",
                   help="process pool start method (default forkserver)")
    p.add_argument("--no-resume", action="store_true", help="re-run every run even when its outputs verify")
    p.add_argument("--verify", choices=("checksum", "quick"), default="checksum",
                   help="resume check: checksum = SHA-256 of the bag files (default); quick = sizes and "
                        "message count")
    p.add_argument("--only", nargs="+", metavar="RUN_ID", help="run only these run ids")
    p.add_argument("--dry-run", action="store_true", help="list the expanded runs (id, seed, parameters, campaign-loader check) and exit")
    p.add_argument("--quiet", action="store_true", help="no per-run progress")
    p.add_argument("--force", action="store_true",
                   help="start even when the disk-space estimate exceeds the free space of --out's volume")
    return p


def _dry_run(spec, plans) -> int:  # type: ignore[no-untyped-def]
    """Print the expanded runs, each checked by the campaign loader; 2 when any is invalid."""
    from hil_campaigns.sweep import validate_plan

    paths: list[str] = []
    for plan in plans:
        paths += [p for p in plan.params if p not in paths]
    print("\t".join(["index", "run_id", "replicate", "seed", *paths, "labels", "check"]))
    bad = 0
    for plan in plans:
        vals = [str(plan.params.get(p, "")) for p in paths]
        err = validate_plan(plan)
        bad += bool(err)
        print("\t".join([str(plan.index), plan.run_id, str(plan.replicate), str(plan.seed), *vals, plan.labels,
                         err or "ok"]))
    print(f"# sweep {spec.name}: {len(plans)} runs ({spec.strategy}, seed {spec.seed}, seed policy "
          f"{spec.seed_policy}, base {spec.base_path}); {bad} refused by the campaign loader", file=sys.stderr)
    return 2 if bad else 0


def _boundary(spec, out, executor, args, progress) -> int:  # type: ignore[no-untyped-def]
    """``strategy: boundary``: the search's rounds, then one line per bracket found."""
    from hil_campaigns import sweep as sweep_mod
    from hil_campaigns.sweep.boundary import run_boundary

    def on_round(k: int, new: int, total: int) -> None:
        print(f"hil sweep: boundary round {k}: {new} new points, {total} in all", file=sys.stderr, flush=True)

    try:
        res = run_boundary(spec, out, executor, run_fn=sweep_mod.DEFAULT_RUN_FN, resume=not args.no_resume,
                           verify=args.verify, progress=progress, force=args.force, on_round=on_round)
    except HilError as exc:
        print(f"\nhil sweep: {one_line(str(exc))}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"\nhil sweep: interrupted; finished runs are kept, re-run to resume the search ({out})",
              file=sys.stderr)
        return 130
    finally:
        executor.close()
    b = spec.boundary
    print(f"boundary {spec.name}: {res.points} points in {res.rounds} rounds ({res.runs_executed} runs executed"
          f"{f', {res.failed} failed' if res.failed else ''}{', stopped by max_runs' if res.stopped_by_budget else ''}); "
          f"{len(res.brackets)} class changes of {b.path}:")
    for br in res.brackets:
        at = f" at {b.onset_path} = {br.onset_s:g}" if br.onset_s is not None else ""
        r = br.row()
        print(f"  {r['class_lo']} -> {r['class_hi']}{at}: between {br.lo:.6g} and {br.hi:.6g} (~{br.estimate:.6g})")
    print("wrote " + ", ".join(str(p) for p in res.written))
    return 1 if res.failed else 0


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from hil_campaigns import sweep as sweep_mod
    from hil_campaigns.sweep import expand, load_sweep, run_sweep
    from hil_campaigns.sweep.executors import make_executor

    try:
        spec = load_sweep(args.sweep)
        if args.dry_run:
            return _dry_run(spec, expand(spec))
        executor = make_executor(args.executor, workers=args.workers, address=args.address,
                                 transfer=args.bag_transfer, start_method=args.start_method)
    except HilError as exc:
        print(f"hil sweep: {one_line(str(exc))}", file=sys.stderr)
        return 2
    out = Path(args.out) if args.out else Path("runs") / "sweeps" / spec.name
    tty = sys.stderr.isatty()

    def progress(state) -> None:  # type: ignore[no-untyped-def]
        if args.quiet:
            return
        if tty:
            print("\r\033[K" + state.line(), end="", file=sys.stderr, flush=True)
        else:
            print(state.line(), file=sys.stderr, flush=True)

    print(f"hil sweep: {spec.name} -> {out} on {executor.describe()}", file=sys.stderr)
    if spec.strategy == "boundary":
        return _boundary(spec, out, executor, args, progress)
    try:
        result = run_sweep(spec, out, executor, run_fn=sweep_mod.DEFAULT_RUN_FN, resume=not args.no_resume,
                           verify=args.verify, only=args.only, progress=progress, force=args.force,
                           on_disk=lambda d: print(f"hil sweep: disk: {d.line()}", file=sys.stderr))
    except HilError as exc:
        print(f"\nhil sweep: {one_line(str(exc))}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"\nhil sweep: interrupted; finished runs are kept, re-run to resume ({out})", file=sys.stderr)
        return 130
    finally:
        executor.close()
    if tty and not args.quiet:
        print(file=sys.stderr)
    speed = result.aggregate_speed
    speed_txt = f", aggregate {speed:.0f}x real time" if speed == speed else ""
    print(f"sweep {spec.name}: {result.total} runs, ok {result.ok}, failed {result.failed}, skipped "
          f"{result.skipped} in {result.wall_s:.1f} s{speed_txt}; index {result.index_parquet}, outcomes "
          f"{result.out_dir / 'aggregate.csv'}")
    return 1 if result.failed else 0


if __name__ == "__main__":
    sys.exit(main())
