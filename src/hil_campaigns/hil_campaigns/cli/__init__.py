"""``hil``: the project's command line, covering what a user needs where ros2cli is absent.

Each sub-command lives in the module that owns the idea and exposes ``main(argv) -> int``; this
file only dispatches: a sub-command's module is imported when it is called, so ``hil --help`` is
instant and needs no rclpy.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence

from hil_common.errors import HilError
from hil_common.rosenv import ensure_loopback_discovery

__all__ = ["COMMANDS", "main", "one_line"]

Main = Callable[[Sequence[str]], int | None]


def one_line(text: str, limit: int = 2000) -> str:
    """``text`` on one line (newlines joined with '; '), at most ``limit`` characters: how every
    sub-command prints an error or a refusal."""
    flat = "; ".join(part.strip() for part in text.splitlines() if part.strip()) or text
    return flat if len(flat) <= limit else flat[: limit - 3] + "..."


def _run() -> Main:
    from hil_campaigns.cli import run
    return run.main


def _report() -> Main:
    from hil_campaigns import report
    return report.main


def _fault() -> Main:
    from hil_campaigns.cli import fault
    return fault.main


def _launch() -> Main:
    from hil_campaigns import launcher
    return launcher.main


def _sweep() -> Main:
    from hil_campaigns.cli import sweep
    return sweep.main


def _dataset() -> Main:
    from hil_campaigns.cli import dataset
    return dataset.main


def _bag() -> Main:
    from hil_campaigns.cli import bag
    return bag.main


def _fit_noise() -> Main:
    from hil_sensors.tools import fit_noise
    return fit_noise.main


def _gnss_ins() -> Main:
    from hil_campaigns.tools import gnss_ins
    return gnss_ins.main


def _soft_fpga() -> Main:
    from hil_adapter_bridge import soft_fpga
    return soft_fpga.main


# name -> (the sub-command's main, imported when called; one-line help)
COMMANDS: dict[str, tuple[Callable[[], Main], str]] = {
    "run": (_run, "run a campaign offline or over the ROS graph and record a bag"),
    "report": (_report, "plots, fault summary and credibility index from a bag"),
    "fault": (_fault, "inject / clear / list faults, load a campaign into a running graph"),
    "launch": (_launch, "start the node graph, each node its own process (Ctrl-C stops it)"),
    "sweep": (_sweep, "expand a sweep file into many labelled runs (process pool or Dask)"),
    "dataset": (_dataset, "export a sweep as a labelled data set (Parquet, HDF5, CSV) with splits and a card"),
    "bag": (_bag, "repair a bag whose recorder was killed; check a bag's per-topic time order"),
    "fit-noise": (_fit_noise, "fit the AR background-noise model (Burg) from a static log"),
    "gnss-ins": (_gnss_ins, "loosely coupled GNSS/INS analysis of a bag (ADAHRS Table 5)"),
    "soft-fpga": (_soft_fpga, "the software FPGA: chip emulators behind the UDP link"),
}


def _usage() -> str:
    width = max(len(n) for n in COMMANDS)
    lines = ["usage: hil COMMAND [ARGS...]", "", "commands:"]
    lines += [f"  {name:<{width}}  {text}" for name, (_, text) in COMMANDS.items()]
    lines += ["", "`hil COMMAND --help` describes one command."]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if not args or args[0] in ("-h", "--help", "help"):
        print(_usage())
        return 0
    name, rest = args[0], args[1:]
    if name not in COMMANDS:
        print(f"hil: unknown command {name!r}; one of: {', '.join(COMMANDS)}", file=sys.stderr)
        return 2
    try:
        ensure_loopback_discovery()
    except HilError as exc:  # e.g. ROS_AUTOMATIC_DISCOVERY_RANGE=bogus: one line, nothing started
        print(f"hil: {exc}", file=sys.stderr)
        return 2
    return int(COMMANDS[name][0]()(rest) or 0)


if __name__ == "__main__":
    sys.exit(main())
