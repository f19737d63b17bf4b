"""``hil fault``: inject, clear, list faults and load campaigns on a running graph (no ros2cli needed).

A small rclpy client of the fault_injector services::

    hil fault inject imu0 bias --axis x --value 0.5 --at 10 --for 5 [--quantity accel] [--layer ...]
                     [--param k=v ...] [--id ID] [--profile ramp --profile-time 2]
                     [--intermittency periodic --period 1 --duty 0.3 | random --rate 2] [--seed N]
                     [--relative]
    hil fault px4 UNIT TYPE [--instance N]
    hil fault clear ID | --all
    hil fault list
    hil fault load FILE [--replace] [--text]

``px4`` is PX4's ``failure`` command (MAV_CMD_INJECT_FAILURE) through the same table as the bridge's
MAVLink server (``hil_faults.models.px4_failure``): UNIT gyro, accel, mag, baro, gps, motor, ...,
TYPE ok, off, stuck, garbage, wrong, slow, delayed, intermittent; ``--instance`` 1-based (1 = imu0),
0 (default) = every instance of the kind whose sensor topics (``/hil/<kind><n>/...``) the graph has.
The fault starts now and lasts until ``ok``, which clears what this front end scheduled there.

``--at`` is the onset in campaign seconds (with ``--relative``: seconds from now), ``--for`` the
duration (0 = permanent). Exit status: 0 accepted, 1 refused (``hil fault <cmd>: refused: <the
node's reason>``), 2 usage error, unreadable file or no fault_injector answering within
``--timeout``. Every error is one line on stderr.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from hil_campaigns.cli import one_line
from hil_campaigns.errors import CampaignError
from hil_common.errors import HilError
from hil_faults.models import catalog, px4_failure
from hil_faults.models.fault import FaultCase, Params, axes_mask_from, axes_names

__all__ = ["build_fault", "build_parser", "main", "parse_param"]


def parse_param(text: str) -> tuple[str, float]:
    """'k=v' -> (k, float(v)); ``line=miso`` becomes the line code."""
    key, sep, value = text.partition("=")
    if not sep or not key:
        raise CampaignError(f"--param {text!r}: expected key=value", field="params")
    if key == "line":
        try:
            return key, float(catalog.line_code(value if not value.isdigit() else int(value)))
        except HilError as exc:
            raise CampaignError(f"--param {text!r}: {exc}", field="params.line") from None
    try:
        return key, float(value)
    except ValueError:
        raise CampaignError(f"--param {text!r}: value must be a number", field=f"params.{key}") from None


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="hil fault", description="talk to a running fault_injector")
    ap.add_argument("--timeout", type=float, default=5.0, help="seconds to wait for the service [5]")
    sub = ap.add_subparsers(dest="cmd", required=True)
    inj = sub.add_parser("inject", help="schedule one fault")
    inj.add_argument("target", help="sensor instance (imu0, mag0, baro0, gnss0, ...)")
    inj.add_argument("mode", help="fault mode: " + ", ".join(sorted({m for ms in catalog.MODES.values()
                                                                    for m in ms})))
    inj.add_argument("--layer", default="measurement", choices=catalog.LAYERS)
    inj.add_argument("--quantity", default="", help="accel|gyro|mag|pressure|temperature|position|velocity")
    inj.add_argument("--axis", "--axes", dest="axes", default="all", help="x, y, z, xy, ... or all [all]")
    inj.add_argument("--value", type=float, default=0.0, help="magnitude (unit per mode, see README)")
    inj.add_argument("--at", type=float, default=0.0, help="onset [s of campaign time]")
    inj.add_argument("--for", dest="duration", type=float, default=0.0, help="duration [s], 0 = permanent")
    inj.add_argument("--relative", action="store_true", help="--at counts from the current sim time")
    inj.add_argument("--param", action="append", default=[], metavar="K=V", help="mode parameter (repeat)")
    inj.add_argument("--id", dest="fault_id", default="", help="fault id (default: assigned by the node)")
    inj.add_argument("--profile", default="step", choices=catalog.PROFILES)
    inj.add_argument("--profile-time", type=float, default=0.0, help="ramp rise time / sine period [s]")
    inj.add_argument("--intermittency", default="none", choices=catalog.INTERMITTENCIES)
    inj.add_argument("--period", type=float, default=0.0, help="periodic: period [s]")
    inj.add_argument("--duty", type=float, default=0.0, help="periodic: on fraction (0, 1]")
    inj.add_argument("--rate", type=float, default=0.0, help="random: mean switching rate [1/s]")
    inj.add_argument("--seed", type=int, default=0)
    px4 = sub.add_parser("px4", help="PX4's failure command: failure UNIT TYPE [-i N]")
    px4.add_argument("unit", help="FAILURE_UNIT: " + ", ".join(px4_failure.UNITS))
    px4.add_argument("type", help="FAILURE_TYPE: " + ", ".join(px4_failure.TYPES))
    px4.add_argument("--instance", "-i", type=int, default=0, help="1 = first instance, 0 = all [0]")
    clr = sub.add_parser("clear", help="remove one fault or all")
    clr.add_argument("fault_id", nargs="?", default="")
    clr.add_argument("--all", action="store_true")
    sub.add_parser("list", help="the scheduled faults and their states")
    load = sub.add_parser("load", help="load the faults of a campaign file (all or nothing)")
    load.add_argument("file")
    load.add_argument("--replace", action="store_true", help="clear the current faults first")
    load.add_argument("--text", action="store_true", help="send the file's text instead of its path")
    return ap


def build_fault(args: argparse.Namespace) -> FaultCase:
    """The FaultCase of an ``inject`` command line (not validated: the node does that)."""
    params = Params(parse_param(p) for p in args.param)
    return FaultCase(fault_id=args.fault_id, target=args.target, quantity=args.quantity,
                     axes_mask=axes_mask_from(args.axes), layer=args.layer, mode=args.mode,
                     magnitude=args.value, params=params, profile=args.profile,
                     profile_time_s=args.profile_time, onset_s=args.at, duration_s=args.duration,
                     intermittency=args.intermittency, period_s=args.period, duty=args.duty,
                     rate_hz=args.rate, seed=args.seed)


def _describe(f: FaultCase, state: str) -> str:
    end = "permanent" if f.duration_s == 0 else f"{f.onset_s + f.duration_s:g} s"
    q = f.quantity or ("-" if f.layer != "measurement" else "main")
    extra = " ".join(f"{k}={v:g}" for k, v in f.params.items())
    return (f"{f.fault_id:<20} {state:<8} {f.target:<7} {q:<9} {axes_names(f.axes_mask):<4} {f.layer:<13} "
            f"{f.mode:<13} {f.magnitude:<10g} {f.onset_s:>8g} s -> {end}" + (f"  {extra}" if extra else ""))


def _call(node: Any, srv_type: Any, name: str, request: Any, timeout: float) -> Any:
    import rclpy

    client = node.create_client(srv_type, name)
    try:
        if not client.wait_for_service(timeout_sec=timeout):
            raise TimeoutError(f"no {name} service within {timeout:g} s (is fault_injector running?)")
        future = client.call_async(request)
        rclpy.spin_until_future_complete(node, future, timeout_sec=timeout)
        if not future.done() or future.result() is None:
            raise TimeoutError(f"{name}: no answer within {timeout:g} s")
        return future.result()
    finally:
        node.destroy_client(client)


def _run(args: argparse.Namespace, node: Any) -> int:
    from hil_faults.conversions import fault_from_msg, fault_to_msg
    from hil_msgs.srv import ClearFault, InjectFault, ListFaults, LoadCampaign

    if args.cmd == "inject":
        req = InjectFault.Request()
        req.fault = fault_to_msg(build_fault(args))
        req.relative_onset = bool(args.relative)
        r = _call(node, InjectFault, "/hil/faults/inject", req, args.timeout)
        if not r.accepted:
            print(f"hil fault {args.cmd}: refused: {one_line(r.reason)}", file=sys.stderr)
            return 1
        print(r.fault_id)
        return 0
    if args.cmd == "px4":
        return _px4(args, node)
    if args.cmd == "clear":
        if bool(args.fault_id) == bool(args.all):
            print("hil fault clear: give a fault id or --all", file=sys.stderr)
            return 2
        req = ClearFault.Request(fault_id=args.fault_id, all=bool(args.all))
        r = _call(node, ClearFault, "/hil/faults/clear", req, args.timeout)
        if not r.accepted:
            print(f"hil fault {args.cmd}: refused: {one_line(r.reason)}", file=sys.stderr)
            return 1
        print(f"cleared {r.cleared}")
        return 0
    if args.cmd == "list":
        r = _call(node, ListFaults, "/hil/faults/list", ListFaults.Request(), args.timeout)
        if not r.faults:
            print("(no faults)")
        for m, state in zip(r.faults, r.states, strict=False):
            print(_describe(fault_from_msg(m), state))
        return 0
    # load
    path = Path(args.file)
    if not path.is_file():
        print(f"hil fault load: {args.file}: no such file", file=sys.stderr)
        return 2
    req = LoadCampaign.Request(replace=bool(args.replace))
    if args.text:
        try:
            req.yaml_text = path.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            print(f"hil fault load: {args.file}: not UTF-8 text", file=sys.stderr)
            return 2
        except OSError as exc:
            print(f"hil fault load: {args.file}: {exc.strerror or exc}", file=sys.stderr)
            return 2
    else:
        req.path = str(path.resolve())
    r = _call(node, LoadCampaign, "/hil/faults/load_campaign", req, args.timeout)
    if not r.accepted:
        hint = ("; the node reads only its campaign_roots: send the file's text with --text"
                if "inside the campaign directories" in r.reason and not args.text else "")
        print(f"hil fault load: refused: {one_line(r.reason)}{hint}", file=sys.stderr)
        return 1
    print("\n".join(r.fault_ids) if r.fault_ids else "(no faults in the file)")
    return 0


def graph_instances(topics: list[str]) -> dict[str, list[str]]:
    """kind -> the sensor instances named by ``/hil/<kind><n>/...`` topics, in instance order."""
    found: dict[str, set[str]] = {}
    for t in topics:
        parts = t.split("/")
        if len(parts) > 3 and parts[1] == "hil":
            kind = catalog.kind_of_target(parts[2])
            if kind is not None and parts[2][len(kind):].isdigit():
                found.setdefault(kind, set()).add(parts[2])
    return {k: sorted(v, key=lambda n: int(n[len(k):])) for k, v in found.items()}


def _px4(args: argparse.Namespace, node: Any) -> int:
    from hil_faults.px4_services import injector_calls

    def call(srv: Any, name: str, req: Any) -> Any:
        return _call(node, srv, name, req, args.timeout)

    list_ids, inject, clear = injector_calls(call)
    instances: dict[str, list[str]] = {}
    if args.instance == 0:  # every instance: the ones the graph publishes (after the injector is found)
        list_ids()
        instances = {k: [] for k in catalog.SENSOR_KINDS}  # a kind without topics: refused, not guessed
        instances.update(graph_instances([n for n, _ in node.get_topic_names_and_types()]))
    plan = px4_failure.plan(args.unit, args.type, args.instance, instances)
    out = px4_failure.execute(plan, list_ids, inject, clear)
    if out.result != px4_failure.RESULT_ACCEPTED:
        word = {px4_failure.RESULT_UNSUPPORTED: "unsupported", px4_failure.RESULT_DENIED: "refused"}.get(
            out.result, "failed")
        print(f"hil fault px4: {word}: {one_line(out.reason)}", file=sys.stderr)
        return 1
    print("\n".join(out.fault_ids) if out.fault_ids else f"(no px4 {plan.unit} faults on {', '.join(plan.targets)})")
    return 0


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.cmd == "px4":
        try:
            px4_failure.unit_code(args.unit)
            px4_failure.type_code(args.type)
        except HilError as exc:
            print(f"hil fault px4: {one_line(str(exc))}", file=sys.stderr)
            return 2
        p = px4_failure.plan(args.unit, args.type, args.instance, {})
        if p.result == px4_failure.RESULT_UNSUPPORTED or (p.result != px4_failure.RESULT_ACCEPTED
                                                           and "param3" in p.reason):
            word = "unsupported" if p.result == px4_failure.RESULT_UNSUPPORTED else "--instance"
            print(f"hil fault px4: {word}: {one_line(p.reason)}", file=sys.stderr)
            return 2 if word == "--instance" else 1
    if args.cmd == "inject":
        try:
            build_fault(args)
        except HilError as exc:
            print(f"hil fault inject: {one_line(str(exc))}", file=sys.stderr)
            return 2
    import rclpy

    from hil_common.rosenv import ensure_loopback_discovery

    ensure_loopback_discovery()
    own = not rclpy.ok()
    if own:
        rclpy.init()
    node = rclpy.create_node("hil_fault_cli")
    try:
        return _run(args, node)
    except TimeoutError as exc:
        print(f"hil fault: {one_line(str(exc))}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    finally:
        node.destroy_node()
        if own:
            rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
