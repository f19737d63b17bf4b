"""Fuzz of fault_injector's InjectFault and LoadCampaign over the node (issue 18 "Must show").

The injector runs on a ``time_base: start`` wall clock (the set-up that crashed on 1e300 onsets) with
its timer ticking while a seeded stream of requests arrives (``forbid_past_onset`` off: how long the
stream takes never decides whether a valid onset is accepted, and the windows of the first seconds
open and close under the timer): valid faults, huge finite values, long
and binary strings, alias bombs, paths outside the campaign roots. Any exception in a callback would
leave ``spin_once`` (the node "exits"); after the stream ListFaults must equal the accepted set and
every refusal must name its field in a reason of at most 200 characters that echoes no file text.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pytest

try:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from hil_msgs.msg import FaultEvent
    from hil_msgs.srv import InjectFault, ListFaults, LoadCampaign
    HAVE_ROS = True
except ImportError:  # pragma: no cover - depends on the environment
    HAVE_ROS = False
if HAVE_ROS:
    from hil_common.qos import QOS_EVENTS
    from hil_faults.conversions import fault_to_msg
    from hil_faults.nodes.fault_injector import MAX_REASON_CHARS, FaultInjector

from hil_faults.models.fault import FaultCase
from hil_faults.models.faultlist import campaigns_dir

pytestmark = [pytest.mark.ros,
              pytest.mark.skipif(not HAVE_ROS, reason="rclpy or hil_msgs not importable (source scripts/env.sh)")]

SECRET = "root:$6$s3cr3tHASH:19000:0:99999:7:::"
BOMB = "a: &a [x, x, x, x, x, x, x, x, x, x]\n" + "".join(
    f"{n}: &{n} [{', '.join(['*' + p] * 10)}]\n" for p, n in zip("abcdef", "bcdefg", strict=True)) \
    + "faults: [*g]\n"


class Node:
    """The injector and a client on one executor in the test's private context."""

    def __init__(self, ctx, roots: list[str]) -> None:  # type: ignore[no-untyped-def]
        params = [Parameter("time_base", value="start"), Parameter("forbid_past_onset", value=False),
                  Parameter("targets", value=["imu0", "mag0", "baro0", "gnss0"])]
        if roots:
            params.append(Parameter("campaign_roots", value=roots))
        self.node = FaultInjector(context=ctx, parameter_overrides=params)
        self.client = rclpy.create_node("fuzz_client", context=ctx)
        self.ex = SingleThreadedExecutor(context=ctx)
        self.ex.add_node(self.node)
        self.ex.add_node(self.client)
        self.cli = {"inject": self.client.create_client(InjectFault, "/hil/faults/inject"),
                    "list": self.client.create_client(ListFaults, "/hil/faults/list"),
                    "load": self.client.create_client(LoadCampaign, "/hil/faults/load_campaign")}

    def call(self, name: str, req):  # type: ignore[no-untyped-def]
        c = self.cli[name]
        assert c.wait_for_service(timeout_sec=5.0)
        fut = c.call_async(req)
        end = time.monotonic() + 10.0
        while not fut.done() and time.monotonic() < end:
            self.ex.spin_once(timeout_sec=0.01)  # a callback exception propagates here: the test fails
        assert fut.done(), f"{name}: no answer within 10 s (the node is blocked)"
        return fut.result()

    def close(self) -> None:
        self.ex.shutdown()
        self.client.destroy_node()
        self.node.destroy_node()


def random_fault(rng: np.random.Generator) -> tuple[FaultCase, str | None]:
    """A fault and the field it breaks (None: valid). Valid onsets lie in the first 5 s (the node
    under test accepts past onsets, so the wall time the stream takes does not matter)."""
    f = FaultCase(target="imu0", quantity="accel", mode="bias", magnitude=float(rng.uniform(-1, 1)),
                  onset_s=float(rng.uniform(0.0, 5.0)), duration_s=float(rng.uniform(0.0, 5.0)),
                  axes_mask=int(rng.integers(0, 8)), seed=int(rng.integers(0, 2**63)))
    kind = int(rng.integers(0, 14))
    huge = float(10.0 ** rng.uniform(8, 308))
    if kind == 0:
        return f.replace(onset_s=huge), "onset_s"
    if kind == 1:
        return f.replace(duration_s=huge), "duration_s"
    if kind == 2:
        return f.replace(intermittency="periodic", period_s=huge, duty=0.5), "period_s"
    if kind == 3:
        return f.replace(profile="sine", profile_time_s=huge), "profile_time_s"
    if kind == 4:
        return f.replace(intermittency="random", rate_hz=huge), "rate_hz"
    if kind == 5:
        return f.replace(magnitude=huge), "magnitude"
    if kind == 6:
        return f.replace(fault_id="x" * int(rng.integers(256, 1_000_000))), "fault_id"
    if kind == 7:
        cps = rng.integers(1, 0xD7FF, int(rng.integers(1, 300)))
        return f.replace(target="".join(map(chr, cps))), "target"
    if kind == 8:
        return f.replace(mode="bias\x07"), "mode"
    if kind == 9:
        return f.replace(axes_mask=int(rng.integers(8, 256))), "axes_mask"
    if kind == 10:
        return f.replace(intermittency="periodic", period_s=float(rng.uniform(1e-3, 2.0)),
                         duty=float(rng.uniform(0.05, 1.0))), None
    if kind == 11:
        return f.replace(intermittency="random", rate_hz=float(rng.uniform(0.1, 50.0))), None
    if kind == 12:
        return f, "params"  # a key too long for Params: set on the message (see random_request)
    return f, None


def random_request(rng: np.random.Generator) -> tuple[InjectFault.Request, str | None]:
    f, bad = random_fault(rng)
    m = fault_to_msg(f)
    if bad == "params":
        m.param_keys, m.param_values = ["k" * int(rng.integers(65, 100_000))], [1.0]
    return InjectFault.Request(fault=m), bad


def service_caller(ex, clients, timeout_s: float, why):  # type: ignore[no-untyped-def]
    """``call(name, request)`` on ``clients[name]``, spinning ``ex`` until the answer; ``why()`` says
    what to look at when none came within ``timeout_s``."""
    def call(name: str, req):  # type: ignore[no-untyped-def]
        fut = clients[name].call_async(req)
        end = time.monotonic() + timeout_s
        while not fut.done() and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.02)
        assert fut.done(), f"{name}: no answer ({why()})"
        return fut.result()
    return call


def fuzz_stream(call, seed: int, n: int, onset_shift_s=lambda: 0.0) -> set[str]:  # type: ignore[no-untyped-def]
    """``n`` fuzzed InjectFault requests, then the hostile LoadCampaign texts and an outside path; each
    answer as expected. Returns the accepted fault ids. ``onset_shift_s()`` moves every onset (a
    graph whose injector forbids past onsets)."""
    rng = np.random.default_rng(seed)
    accepted: set[str] = set()
    for _ in range(n):
        req, bad = random_request(rng)
        req.fault.onset_s += onset_shift_s()
        r = call("inject", req)
        assert r.accepted == (bad is None), (bad, r.reason)
        if r.accepted:
            accepted.add(r.fault_id)
    for text in (BOMB, "faults:\n  - {target: imu0, mode: bias, onset_s: 30, intermittency: periodic, "
                 "period_s: 1.0e12, duty: 0.5}\n"):
        assert not call("load", LoadCampaign.Request(yaml_text=text)).accepted
    assert not call("load", LoadCampaign.Request(path="/etc/shadow")).accepted
    return accepted


def test_fuzzed_requests_never_stop_the_node_and_listing_equals_the_accepted(ros_context, tmp_path):
    root = tmp_path / "lib"
    root.mkdir()
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "secret.yaml").write_text(f"faults: []\nx: {SECRET}\n")
    (root / "secret.txt").write_text(SECRET + "\n")
    (root / "scalar.yaml").write_text(SECRET + "\n")
    (root / "shadowkeys.yaml").write_text(f"{SECRET}: 1\nfaults: 3\n")
    (root / "base_out.yaml").write_text(f"base: {outside / 'secret.yaml'}\nfaults: []\n")
    (root / "base_etc.yaml").write_text("base: /etc/passwd\nfaults: []\n")
    (root / "binary.yaml").write_bytes(b"faults: [\xff\xfe\x00\x01]\n")
    (root / "ok.yaml").write_text("faults:\n  - {target: imu0, mode: bias, magnitude: 0.1, onset_s: 40.0}\n")
    n = Node(ros_context, [str(root), str(campaigns_dir())])
    accepted: set[str] = set()
    rng = np.random.default_rng(18)
    try:
        def check_refusal(r, field: str | None, *, secret_free: bool = True) -> None:  # type: ignore[no-untyped-def]
            assert not r.accepted, r
            assert len(r.reason) <= MAX_REASON_CHARS
            if field is not None:
                assert f"'{field}" in r.reason or f"{field}'" in r.reason, (field, r.reason)
            if secret_free:
                assert "s3cr3t" not in r.reason and "root:" not in r.reason, r.reason

        # InjectFault: 400 random requests, the timer ticking on the wall clock in between
        for _ in range(400):
            req, bad = random_request(rng)
            r = n.call("inject", req)
            if bad is None:
                assert r.accepted, r.reason
                accepted.add(r.fault_id)
            else:
                check_refusal(r, bad, secret_free=False)

        # LoadCampaign: outside the roots, not YAML, hostile YAML; each refusal names its field
        missing = n.call("load", LoadCampaign.Request(path=str(outside / "absent.yaml")))
        exists = n.call("load", LoadCampaign.Request(path=str(outside / "secret.yaml")))
        for r in (missing, exists):
            check_refusal(r, "path")
            assert "not a campaign file inside the campaign directories" in r.reason
        assert missing.reason.replace("absen", "secre") == exists.reason  # same words: existence unsaid
        for path in ("/etc/shadow", "/etc/passwd", "/proc/self/environ", str(root / ".." / "outside" / "secret.yaml"),
                     "../../../../../../etc/passwd", "x" * 1_000_000, "x" * 300, "y" * 300 + ".yaml",
                     "\x00/etc/passwd"):
            check_refusal(n.call("load", LoadCampaign.Request(path=path)), "path")
        check_refusal(n.call("load", LoadCampaign.Request(path=str(root / "secret.txt"))), "path")
        for name in ("scalar.yaml", "shadowkeys.yaml", "binary.yaml"):
            check_refusal(n.call("load", LoadCampaign.Request(path=str(root / name))), None)
        for name in ("base_out.yaml", "base_etc.yaml"):
            check_refusal(n.call("load", LoadCampaign.Request(path=str(root / name))), "base")
        check_refusal(n.call("load", LoadCampaign.Request(yaml_text=f"base: {outside / 'secret.yaml'}\n"
                                                          "faults: []\n")), "base")
        bomb = n.call("load", LoadCampaign.Request(yaml_text=BOMB))
        check_refusal(bomb, None)
        assert "values (aliases expanded)" in bomb.reason  # the node budget cut the expansion
        big = n.call("load", LoadCampaign.Request(yaml_text="faults: []\nx: '" + "y" * 1_000_000 + "'\nz: [\n"))
        check_refusal(big, None)
        for text in ("faults:\n  - {target: imu0, mode: bias, onset_s: 1.0e300}\n",
                     "faults:\n  - {target: imu0, mode: bias, onset_s: 30, intermittency: periodic, "
                     "period_s: 1.0e12, duty: 0.5}\n",
                     "faults:\n  - {target: imu0, mode: bias, onset_s: 30, fault_id: '" + "i" * 300 + "'}\n",
                     "faults:\n  - {target: imu0, mode: bias, onset_s: 30, axes_mask: 300}\n",
                     "faults:\n  - {target: \"imu0\\x01\", mode: bias, onset_s: 30}\n"):
            r = n.call("load", LoadCampaign.Request(yaml_text=text))
            check_refusal(r, "faults[0]")
        digits = n.call("load", LoadCampaign.Request(
            yaml_text="faults:\n  - {target: imu0, mode: bias, onset_s: " + "9" * 5000 + "}\n"))
        check_refusal(digits, None)  # PyYAML's int constructor fails before a field is known
        assert "<yaml_text>: not valid YAML: a number too long to convert" in digits.reason
        ok = n.call("load", LoadCampaign.Request(path=str(root / "ok.yaml")))
        assert ok.accepted and list(ok.fault_ids) == ["f1-bias"]
        again = n.call("load", LoadCampaign.Request(path="ok.yaml"))  # relative to the first root
        assert again.accepted and list(again.fault_ids) == ["f1-bias"]
        accepted.add("f1-bias")

        # the node is alive and its listing is exactly what it accepted
        end = time.monotonic() + 0.3
        while time.monotonic() < end:  # let the timer run over the accepted set
            n.ex.spin_once(timeout_sec=0.01)
        listing = n.call("list", ListFaults.Request())
        assert {m.fault_id for m in listing.faults} == accepted
        assert all(math.isfinite(m.onset_s) and m.onset_s <= 1e7 for m in listing.faults)
        assert n.node.dropped == 0
    finally:
        n.close()


def test_reasons_are_capped_and_the_log_event_is_short(ros_context):
    n = Node(ros_context, [])
    try:
        events: list[FaultEvent] = []
        n.client.create_subscription(FaultEvent, "/hil/faults/events", events.append, QOS_EVENTS)
        m = fault_to_msg(FaultCase(target="imu0", mode="bias", onset_s=10.0))
        m.mode = "bias" + "z" * 1_000_000
        r = n.call("inject", InjectFault.Request(fault=m))
        assert not r.accepted and len(r.reason) <= MAX_REASON_CHARS and "field 'mode'" in r.reason
        end = time.monotonic() + 5.0
        while not events and time.monotonic() < end:
            n.ex.spin_once(timeout_sec=0.02)
        assert events and events[0].event == FaultEvent.REJECTED and len(events[0].fault.mode) == 255
        assert len(events[0].detail) <= MAX_REASON_CHARS
        r = n.call("load", LoadCampaign.Request(
            yaml_text="faults:\n  - {target: imu0, mode: bias, onset_s: 9, quantity: '" + "k" * 1_000_000 + "'}\n"))
        assert not r.accepted and len(r.reason) <= MAX_REASON_CHARS and "field 'faults[0]" in r.reason
        assert n.node.campaign_roots == [campaigns_dir().resolve()]  # the default root
    finally:
        n.close()


def test_a_node_without_roots_refuses_every_path(ros_context, tmp_path):
    n = Node(ros_context, [str(tmp_path / "empty")])
    try:
        r = n.call("load", LoadCampaign.Request(path=str(Path(campaigns_dir()) / "default.yaml")))
        assert not r.accepted and "not a campaign file inside the campaign directories" in r.reason
    finally:
        n.close()


def test_the_injector_process_survives_the_fuzz(ros_context):
    """The console node in its own process (as launched), 120 fuzzed requests from here: the process
    is still running afterwards and lists exactly what it accepted."""
    import os
    import subprocess
    import sys
    import tempfile

    domain = ros_context.get_domain_id()
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
    log = tempfile.TemporaryFile()  # the node's log (a pipe could fill and block it)
    proc = subprocess.Popen([sys.executable, "-m", "hil_faults.nodes.fault_injector", "--ros-args",
                             "-p", "time_base:=start", "-p", "forbid_past_onset:=false", "-p", "targets:=[imu0]"],
                            env=env, stdout=subprocess.DEVNULL, stderr=log)
    ctx = ros_context
    client = rclpy.create_node("fuzz_proc_client", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(client)
    try:
        cli = {"inject": client.create_client(InjectFault, "/hil/faults/inject"),
               "list": client.create_client(ListFaults, "/hil/faults/list"),
               "load": client.create_client(LoadCampaign, "/hil/faults/load_campaign")}
        assert cli["inject"].wait_for_service(timeout_sec=30.0), "fault_injector did not come up"

        call = service_caller(ex, cli, 10.0, lambda: f"process alive: {proc.poll() is None}")
        accepted = fuzz_stream(call, 1800, 120)
        end = time.monotonic() + 0.5
        while time.monotonic() < end:
            ex.spin_once(timeout_sec=0.02)
        if proc.poll() is not None:
            log.seek(0)
            pytest.fail("fault_injector exited: " + log.read().decode(errors="replace")[-2000:])
        assert {m.fault_id for m in call("list", ListFaults.Request()).faults} == accepted
    finally:
        ex.shutdown()
        client.destroy_node()
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=5)
        log.close()


@pytest.mark.slow
def test_the_launched_graph_survives_the_fuzz(tmp_path):
    """Issue 18's "Must show", on the launched default graph (dynamics, four sensors, injector,
    recorder: `hil launch config/launch/default.yaml`): 80 fuzzed InjectFault requests and the hostile
    LoadCampaign texts and paths reach the graph's injector while the flight runs. No node exits (the
    launcher reports every exit), ListFaults equals the accepted set, and imu0, the node the
    1e12-period fault used to kill with the injector, keeps publishing afterwards."""
    import os
    import signal
    import subprocess
    import sys

    from ros_helpers import private_domain
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Imu

    from hil_common.qos import QOS_SENSOR_DATA

    root = Path(__file__).resolve().parents[2]
    if not (root / "install" / "hil_dynamics" / "lib" / "hil_dynamics" / "dynamics_node").exists():
        pytest.skip("workspace not built (bin/hil setup)")
    domain = private_domain()
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
    log_path = tmp_path / "launch.log"
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    with log_path.open("w") as log_file:
        launcher = subprocess.Popen(
            [sys.executable, "-m", "hil_campaigns.cli", "launch", str(root / "config" / "launch" / "default.yaml")],
            cwd=tmp_path, env=env, stdout=log_file, stderr=subprocess.STDOUT, text=True)
        client = rclpy.create_node("graph_fuzz_client", context=ctx)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(client)
        try:
            cli = {"inject": client.create_client(InjectFault, "/hil/faults/inject"),
                   "list": client.create_client(ListFaults, "/hil/faults/list"),
                   "load": client.create_client(LoadCampaign, "/hil/faults/load_campaign")}
            imu_stamps: list[int] = []
            clock_s = [0.0]  # the graph's sim time: the injector's campaign time (time_base sim)
            client.create_subscription(Clock, "/clock", lambda m: clock_s.__setitem__(
                0, m.clock.sec + m.clock.nanosec * 1e-9), QOS_SENSOR_DATA)
            client.create_subscription(Imu, "/hil/imu0/imu", lambda m: imu_stamps.append(
                m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec), QOS_SENSOR_DATA)
            deadline = time.monotonic() + 180
            while "the recorder is ready" not in log_path.read_text() or not cli["inject"].service_is_ready():
                assert launcher.poll() is None and time.monotonic() < deadline, log_path.read_text()[-3000:]
                ex.spin_once(timeout_sec=0.1)

            call = service_caller(ex, cli, 30.0, lambda: "launch log:\n" + log_path.read_text()[-3000:])
            # valid onsets 2 s ahead of the flight: the graph's injector forbids past onsets
            accepted = fuzz_stream(call, 1801, 80, lambda: clock_s[0] + 2.0)
            assert accepted, "the stream accepted no fault: nothing reached the sensors"
            assert {m.fault_id for m in call("list", ListFaults.Request()).faults} == accepted
            seen = len(imu_stamps)
            end = time.monotonic() + 60
            while len(imu_stamps) < seen + 50:  # imu0 still samples, faults and all
                assert time.monotonic() < end, f"imu0 stopped publishing:\n{log_path.read_text()[-3000:]}"
                ex.spin_once(timeout_sec=0.05)
            log = log_path.read_text()
            assert launcher.poll() is None and "exited with code" not in log, log[-3000:]
            launcher.send_signal(signal.SIGINT)
            launcher.wait(timeout=120)
        finally:
            ex.shutdown()
            client.destroy_node()
            rclpy.try_shutdown(context=ctx)
            if launcher.poll() is None:
                launcher.terminate()
                launcher.wait(timeout=60)
    log = log_path.read_text()
    assert launcher.returncode == 0 and "exited with code" not in log, log[-3000:]
