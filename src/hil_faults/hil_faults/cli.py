"""``hil``: the project's command line, covering what a user needs where ros2cli is absent.

Each sub-command lives in the module that owns the idea and exposes ``main(argv) -> int``; this
file only dispatches (imports are lazy so ``hil --help`` is instant and needs no rclpy).
"""

from __future__ import annotations

import importlib
import sys

from hil_faults.rosenv import ensure_loopback_discovery

__all__ = ["COMMANDS", "main"]

# name -> (module, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "run": ("hil_faults.runner_cli", "run a campaign offline or over the ROS graph and record a bag"),
    "report": ("hil_faults.report", "plots, fault summary and credibility index from a bag"),
    "fault": ("hil_faults.fault_cli", "inject / clear / list faults, load a campaign into a running graph"),
    "launch": ("hil_faults.launcher", "start the node graph, each node its own process (Ctrl-C stops it)"),
    "sweep": ("hil_faults.sweep_cli", "expand a sweep file into many labelled runs (process pool or Dask)"),
    "fit-noise": ("hil_sensors.tools.fit_noise", "fit the AR background-noise model (Burg) from a static log"),
    "gnss-ins": ("hil_sensors.tools.gnss_ins", "loosely coupled GNSS/INS analysis of a bag (ADAHRS Table 5)"),
    "soft-fpga": ("hil_adapter_bridge.soft_fpga", "the software FPGA: chip emulators behind the UDP link"),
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
    ensure_loopback_discovery()
    module = importlib.import_module(COMMANDS[name][0])
    return int(module.main(rest) or 0)


if __name__ == "__main__":
    sys.exit(main())
