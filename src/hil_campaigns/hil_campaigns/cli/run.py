"""``hil run CAMPAIGN``: run a campaign offline or over the ROS graph, show progress, record a bag.

The bag directory is ``<out>/<campaign name>`` (``--out`` defaults to ``runs/<name>-<local time>``;
only the parent directory's name carries the wall clock, never the bag). Progress goes to stderr
(one line rewritten in place on a terminal, a line per 10 % otherwise); the one-line summary (bag
path, messages, sim s, wall s, faults) goes to stdout. Exit status 0 on success, 2 for a bad
campaign or argument (the message names the file, line and field), 1 for a file-system error
(read-only or full disk, ...: ``hil run: <path>: <cause>``, and a bag begun there is said to be
incomplete). Every error is one line on stderr; a traceback means a bug: only the project's own
errors (``hil_common.errors.HilError`` and its subclasses: ``CampaignError``, ``FaultError``, ...)
and file-system errors are bad input, any other exception (a plain ``ValueError`` included)
propagates with its traceback.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TextIO

from hil_campaigns.cli import one_line
from hil_campaigns.errors import CampaignError
from hil_common.errors import HilError

__all__ = ["main"]


class _Progress:
    """Progress printer for ``run_campaign(progress=...)``."""

    def __init__(self, stream: TextIO, quiet: bool = False) -> None:
        self.stream, self.quiet = stream, quiet
        self.tty = bool(getattr(stream, "isatty", lambda: False)())
        self.t0 = time.perf_counter()
        self._last: tuple[str, int] = ("", -1)

    def __call__(self, stage: str, done_s: float, total_s: float) -> None:
        if self.quiet or total_s <= 0:
            return
        frac = min(max(done_s / total_s, 0.0), 1.0)
        wall = time.perf_counter() - self.t0
        line = f"[{'#' * int(frac * 30):<30}] {frac * 100:5.1f} %  {done_s:8.2f} / {total_s:g} s sim  {wall:7.2f} s wall  {stage}"
        if self.tty:
            self.stream.write("\r" + line + ("\n" if frac >= 1.0 and stage != "dynamics" else ""))
            self.stream.flush()
        elif (stage, int(frac * 10)) != self._last:
            self._last = (stage, int(frac * 10))
            self.stream.write(line + "\n")
            self.stream.flush()


def os_error_line(exc: OSError, out: Path | None) -> str:
    """``<path>: <cause> (errno NAME)`` of a file-system error; with ``out`` (the run had begun
    writing there), that what is there is incomplete."""
    import errno as errno_mod

    path = exc.filename if exc.filename is not None else (str(out) if out is not None else "?")
    name = errno_mod.errorcode.get(exc.errno or 0, "")
    cause = (exc.strerror or one_line(str(exc))) + (f" ({name})" if name else "")
    tail = f"; the output under {out} is incomplete" if out is not None else ""
    return one_line(f"{path}: {cause}{tail}")


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="hil run", description=__doc__.split("\n\n")[0])
    ap.add_argument("campaign", help="campaign file, or a name in config/campaigns (default, fpga_fig9_accel_x, "
                                     "modes/imu0_bias, ...)")
    ap.add_argument("--mode", choices=("offline", "ros"), default="offline",
                    help="offline: one process, no middleware (default); ros: the node graph in lockstep")
    ap.add_argument("--out", type=Path, default=None, help="output directory (default runs/<name>-<time>)")
    ap.add_argument("--storage", choices=("mcap", "sqlite3"), default="mcap", help="rosbag2 storage (default mcap)")
    ap.add_argument("--seed", type=int, default=None, help="override the campaign seed")
    ap.add_argument("--duration", type=float, default=None, metavar="S", help="override duration_s [s]")
    ap.add_argument("--dut", choices=("reference", "none"), default=None,
                    help="override the campaign's device under test: reference (the reference autopilot flies, "
                         "closed loop) or none (the truth-state controller, open loop)")
    ap.add_argument("--quiet", action="store_true", help="no progress output")
    args = ap.parse_args(list(argv) if argv is not None else None)

    from hil_campaigns.campaign import load_campaign
    from hil_campaigns.runner import run_campaign

    out: Path | None = None  # set once the run begins writing
    try:
        campaign = load_campaign(args.campaign, seed=args.seed)
        if args.duration is not None:
            if not 0 < args.duration <= 86400:
                raise CampaignError(f"--duration: {args.duration} outside (0, 86400] s")
            campaign = dataclasses.replace(campaign, duration_s=float(args.duration))
        if args.dut is not None:
            campaign = dataclasses.replace(campaign, dut=dataclasses.replace(campaign.dut, name=args.dut))
        out = args.out or Path("runs") / f"{campaign.name}-{time.strftime('%Y%m%d-%H%M%S')}"
        result = run_campaign(campaign, out, mode=args.mode, storage=args.storage,
                              progress=_Progress(sys.stderr, args.quiet))
    except HilError as exc:  # CampaignError, FaultError, DynamicsError, ...: bad input (a bare ValueError is a bug)
        print(f"hil run: {one_line(str(exc))}", file=sys.stderr)
        return 2
    except OSError as exc:  # read-only or full disk, a directory given as a file, ...
        print(f"hil run: {os_error_line(exc, out)}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("hil run: interrupted; an offline bag is left without metadata, a --mode ros bag is closed and "
              "marked incomplete (hil.incomplete; `hil report` says so first)", file=sys.stderr)
        return 130
    print(result.summary())
    return 0


if __name__ == "__main__":
    sys.exit(main())
