"""fault_injector node: services, latched FaultSet, events with sim stamps, refusals change nothing.

Launch-free: an rclpy context of our own on a private ROS domain, the injector and a test node on one
SingleThreadedExecutor, sim time driven by publishing /clock, bounded waits.
"""

from __future__ import annotations

import math
import threading
import time

import pytest
from ros_helpers import new_context

try:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from rosgraph_msgs.msg import Clock

    from hil_msgs.msg import FaultEvent, FaultSet
    from hil_msgs.srv import ClearFault, InjectFault, ListFaults, LoadCampaign
    HAVE_ROS = True
except ImportError:  # pragma: no cover - depends on the environment
    HAVE_ROS = False
if HAVE_ROS:  # the project's modules import unguarded: a broken import fails, never skips
    from hil_common.qos import QOS_EVENTS
    from hil_common.qos import QOS_LATCHED as QOS_FAULT_SET
    from hil_faults.conversions import fault_to_msg
    from hil_faults.nodes.fault_injector import FaultInjector, bounded_copy, cap_reason

from hil_faults.models.fault import MAX_ID_BYTES, MAX_NAME_BYTES, MAX_PARAMS, STR_FIELDS, FaultCase
from hil_faults.models.faultlist import campaigns_dir

pytestmark = [pytest.mark.ros,
              pytest.mark.skipif(not HAVE_ROS, reason="rclpy or hil_msgs not importable (source scripts/env.sh)")]

S = 1_000_000_000


def bias(**kw: object) -> FaultCase:
    base = dict(target="imu0", quantity="accel", mode="bias", magnitude=0.5, onset_s=10.0, duration_s=5.0,
                axes_mask=1)
    base.update(kw)
    return FaultCase(**base)  # type: ignore[arg-type]


class Harness:
    def __init__(self, params: list[Parameter] | None = None, targets: list[str] | None = None) -> None:
        self.ctx = new_context()  # a private domain (test/ros_helpers.py)
        overrides = [Parameter("use_sim_time", value=True)]
        if targets is None:
            overrides.append(Parameter("targets", value=["imu0", "gnss0"]))
        self.node = FaultInjector(context=self.ctx, parameter_overrides=overrides + (params or []))
        self.test = rclpy.create_node("injector_test", context=self.ctx)
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)
        self.ex.add_node(self.test)
        self.events: list[FaultEvent] = []
        self.sets: list[FaultSet] = []
        self.test.create_subscription(FaultEvent, "/hil/faults/events", self.events.append, QOS_EVENTS)
        self.clock = self.test.create_publisher(Clock, "/clock", 10)
        self.clients = {n: self.test.create_client(t, f"/hil/faults/{n}") for n, t in [
            ("inject", InjectFault), ("clear", ClearFault), ("list", ListFaults), ("load_campaign", LoadCampaign)]}

    def close(self) -> None:
        self.ex.shutdown()
        self.test.destroy_node()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.ctx)

    def spin_until(self, cond, timeout: float = 5.0) -> bool:  # type: ignore[no-untyped-def]
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if cond():
                return True
            self.ex.spin_once(timeout_sec=0.02)
        return bool(cond())

    def call(self, name: str, req):  # type: ignore[no-untyped-def]
        client = self.clients[name]
        assert client.wait_for_service(timeout_sec=5.0)
        fut = client.call_async(req)
        assert self.spin_until(fut.done)
        return fut.result()

    def set_time(self, t_s: float) -> None:
        t_ns = int(round(t_s * S))
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(t_ns, S)
        ok = False
        end = time.monotonic() + 5.0
        while not ok and time.monotonic() < end:  # /clock is best effort: publish until it lands
            self.clock.publish(msg)
            ok = self.spin_until(lambda: self.node.now_ns() == t_ns, timeout=0.2)
        assert ok, f"sim time did not reach {t_s} s"

    def inject(self, f: FaultCase, relative: bool = False):  # type: ignore[no-untyped-def]
        return self.call("inject", InjectFault.Request(fault=fault_to_msg(f), relative_onset=relative))

    def listing(self) -> list[tuple[str, str]]:
        r = self.call("list", ListFaults.Request())
        return [(m.fault_id, s) for m, s in zip(r.faults, r.states, strict=True)]

    def late_set(self) -> FaultSet:
        """The FaultSet a subscriber created now receives (transient local)."""
        got: list[FaultSet] = []
        sub = self.test.create_subscription(FaultSet, "/hil/faults/set", got.append, QOS_FAULT_SET)
        assert self.spin_until(lambda: bool(got))
        self.test.destroy_subscription(sub)
        return got[-1]


@pytest.fixture
def h():
    harness = Harness()
    harness.set_time(1.0)
    yield harness
    harness.close()


def test_inject_list_and_the_latched_set_reaches_a_late_subscriber(h):
    r = h.inject(bias())
    assert r.accepted and r.fault_id == "i1-bias" and r.reason == ""
    assert h.listing() == [("i1-bias", "armed")]
    s = h.late_set()
    assert [m.fault_id for m in s.faults] == ["i1-bias"] and s.faults[0].magnitude == 0.5
    assert s.revision == 1 and s.header.stamp.sec == 1
    assert h.spin_until(lambda: any(e.event == FaultEvent.ARMED for e in h.events))


@pytest.mark.parametrize("bad, field, allowed", [
    (dict(target="imu9"), "target", "allowed: gnss0, imu0"),
    (dict(mode="melt"), "mode", "allowed: scale, bias"),
    (dict(magnitude=math.nan), "magnitude", "must be finite"),
    (dict(magnitude=math.inf), "magnitude", "must be finite"),
    (dict(duration_s=-2.0), "duration_s", "must be >= 0"),
    (dict(magnitude=1.0e5), "magnitude", "allowed: [-2000, 2000] m/s^2"),
    (dict(onset_s=0.5), "onset_s", "in the past (now 1 s)"),
    (dict(quantity="pressure"), "quantity", "allowed: '', accel, gyro, temperature"),
])
def test_bad_requests_are_refused_with_the_field_and_change_nothing(h, bad, field, allowed):
    assert h.inject(bias(onset_s=5.0)).accepted
    before = h.late_set()
    r = h.inject(bias(**bad))
    assert not r.accepted and r.fault_id == ""
    assert f"field '{field}'" in r.reason and allowed in r.reason
    assert h.listing() == [("i1-bias", "armed")]
    after = h.late_set()
    assert after.revision == before.revision and [m.fault_id for m in after.faults] == ["i1-bias"]
    assert h.spin_until(lambda: any(e.event == FaultEvent.REJECTED and f"field '{field}'" in e.detail
                                    for e in h.events))


def test_duplicate_id_and_unknown_clear_are_refused(h):
    assert h.inject(bias(fault_id="mine")).accepted
    r = h.inject(bias(fault_id="mine", magnitude=1.0))
    assert not r.accepted and "field 'fault_id'" in r.reason and "already scheduled" in r.reason
    c = h.call("clear", ClearFault.Request(fault_id="nope"))
    assert not c.accepted and c.cleared == 0 and "unknown fault id 'nope'; allowed: mine" in c.reason
    assert h.listing() == [("mine", "armed")]


def test_clear_one_and_all(h):
    ids = [h.inject(bias(onset_s=t)).fault_id for t in (5.0, 6.0, 7.0)]
    c = h.call("clear", ClearFault.Request(fault_id=ids[1]))
    assert c.accepted and c.cleared == 1
    assert [i for i, _ in h.listing()] == [ids[0], ids[2]]
    c = h.call("clear", ClearFault.Request(all=True))
    assert c.accepted and c.cleared == 2 and h.listing() == []
    assert h.late_set().faults == []
    assert h.spin_until(lambda: sum(e.event == FaultEvent.CLEARED for e in h.events) == 3)


def test_relative_onset_counts_from_the_current_sim_time(h):
    h.set_time(20.0)
    r = h.inject(bias(onset_s=2.0), relative=True)
    assert r.accepted
    assert h.late_set().faults[0].onset_s == pytest.approx(22.0)


def test_events_carry_the_exact_window_times(h):
    assert h.inject(bias(fault_id="w", onset_s=10.0, duration_s=5.0)).accepted
    h.set_time(9.0)
    h.set_time(12.345)
    assert h.spin_until(lambda: any(e.event == FaultEvent.ACTIVE for e in h.events))
    assert h.listing() == [("w", "active")]
    h.set_time(16.0)
    assert h.spin_until(lambda: any(e.event == FaultEvent.INACTIVE for e in h.events))
    act = [e for e in h.events if e.event == FaultEvent.ACTIVE][0]
    ina = [e for e in h.events if e.event == FaultEvent.INACTIVE][0]
    assert act.t_ns == 10 * S and act.header.stamp.sec == 10 and act.fault_id == "w"
    assert ina.t_ns == 15 * S and ina.detail == "window closed"
    assert h.listing() == [("w", "expired")]


def test_load_campaign_from_path_and_text_all_or_nothing(h):
    path = campaigns_dir() / "default.yaml"
    r = h.call("load_campaign", LoadCampaign.Request(path=str(path)))
    assert r.accepted and list(r.fault_ids) == ["accel-bias-x", "gyro-noise", "baro-stuck"]
    assert h.node.schedule.targets is not None and "baro0" in h.node.schedule.targets
    before = h.late_set()
    text = ("faults:\n"
            "  - {target: imu0, mode: bias, magnitude: 0.1, onset_s: 30.0}\n"
            "  - {target: imu0, mode: bias, magnitude: 1.0e9, onset_s: 31.0}\n")
    bad = h.call("load_campaign", LoadCampaign.Request(yaml_text=text))
    assert not bad.accepted and "<yaml_text>:3: field 'faults[1].magnitude'" in bad.reason
    assert h.late_set().revision == before.revision
    assert [i for i, _ in h.listing()] == ["accel-bias-x", "gyro-noise", "baro-stuck"]
    again = h.call("load_campaign", LoadCampaign.Request(path=str(path)))  # the same file again: idempotent
    assert again.accepted and list(again.fault_ids) == ["accel-bias-x", "gyro-noise", "baro-stuck"]
    assert h.late_set().revision == before.revision
    ok = h.call("load_campaign", LoadCampaign.Request(yaml_text=text.splitlines()[0] + "\n"
                                                       + text.splitlines()[1] + "\n", replace=True))
    assert ok.accepted and [i for i, _ in h.listing()] == ["f1-bias"]
    neither = h.call("load_campaign", LoadCampaign.Request())
    assert not neither.accepted and "give exactly one" in neither.reason


def test_campaign_parameter_schedules_its_faults_at_start():
    harness = Harness([Parameter("campaign", value=str(campaigns_dir() / "adahrs_table4.yaml"))])
    try:
        s = harness.late_set()
        assert len(s.faults) == 5 and s.faults[0].fault_id == "t4-pll-down"
    finally:
        harness.close()


def test_fault_cli_inject_list_clear_load(h, monkeypatch, capsys):
    from hil_campaigns.cli import fault as fault_cli

    monkeypatch.setenv("ROS_DOMAIN_ID", str(h.ctx.get_domain_id()))  # the harness's private domain
    stop = threading.Event()

    def spin() -> None:
        while not stop.is_set():
            h.ex.spin_once(timeout_sec=0.02)

    th = threading.Thread(target=spin, daemon=True)
    th.start()
    try:  # each call is a new DDS participant (about a second of discovery): keep them few
        assert fault_cli.main(["inject", "imu0", "open", "--layer", "communication", "--param", "line=miso",
                               "--param", "byte_count=2", "--at", "12", "--for", "5", "--id", "busopen"]) == 0
        assert capsys.readouterr().out.strip() == "busopen"
        assert fault_cli.main(["inject", "imu0", "bias", "--axis", "x", "--value", "nan", "--at", "10"]) == 1
        assert "field 'magnitude': must be finite" in capsys.readouterr().err
        assert fault_cli.main(["list"]) == 0
        out = capsys.readouterr().out
        assert "busopen" in out and "armed" in out and "line=1" in out and "byte_count=2" in out
        assert fault_cli.main(["load", str(campaigns_dir() / "default.yaml"), "--replace"]) == 0
        assert "baro-stuck" in capsys.readouterr().out
        assert [f.fault_id for f in h.node.schedule.faults] == ["accel-bias-x", "gyro-noise", "baro-stuck"]
        assert fault_cli.main(["clear", "--all"]) == 0
        assert "cleared 3" in capsys.readouterr().out
    finally:
        stop.set()
        th.join(timeout=5.0)
    assert h.node.schedule.faults == ()


def test_without_the_targets_parameter_any_kind_n_name_is_a_target():
    harness = Harness(targets=[])
    try:
        harness.set_time(1.0)
        assert harness.inject(bias(target="imu3")).accepted
        r = harness.inject(bias(target="lidar0"))
        assert not r.accepted and "unknown target 'lidar0'; allowed: names <kind><n>" in r.reason
        assert [i for i, _ in harness.listing()] == ["i1-bias"]
    finally:
        harness.close()


def test_the_timer_looks_only_at_faults_whose_transition_is_due(h, monkeypatch):
    """2,000 armed faults and one periodic one: a tick evaluates the due fault only, and its events
    still carry the exact edge times."""
    import hil_faults.nodes.fault_injector as fi

    lines = ["faults:"] + [f"  - {{target: imu0, mode: bias, magnitude: 0.1, onset_s: {100 + i}.0}}"
                           for i in range(2000)]
    lines.append("  - {target: imu0, mode: bias, magnitude: 0.1, onset_s: 2.0, duration_s: 3.0, "
                 "fault_id: per, intermittency: periodic, period_s: 1.0, duty: 0.25}")
    r = h.call("load_campaign", LoadCampaign.Request(yaml_text="\n".join(lines) + "\n"))
    assert r.accepted and len(r.fault_ids) == 2001
    evaluated: list[str] = []
    real = fi.tick_events

    def counting(f, *a):  # type: ignore[no-untyped-def]
        evaluated.append(f.fault_id)
        return real(f, *a)

    monkeypatch.setattr(fi, "tick_events", counting)
    h.set_time(1.5)
    assert h.spin_until(lambda: len(evaluated) >= 2001)  # the first tick after a load sees every new fault
    evaluated.clear()
    listed: list[int] = []  # reads of the whole fault list (a tick must not walk all 2,001 faults)
    all_faults = fi.FaultSchedule.faults

    def counted(self):  # type: ignore[no-untyped-def]
        listed.append(len(self))
        return all_faults.fget(self)  # type: ignore[attr-defined]

    monkeypatch.setattr(fi.FaultSchedule, "faults", property(counted))

    def edges() -> list[tuple[int, int]]:
        return [(e.t_ns, e.event) for e in h.events if e.fault_id == "per" and e.event in
                (FaultEvent.ACTIVE, FaultEvent.INACTIVE)]

    for t, n_edges in ((1.6, 0), (1.7, 0), (2.1, 1), (2.2, 1), (2.3, 2), (2.6, 2), (3.05, 3)):
        h.set_time(t)
        t_ns = int(round(t * S))
        # the timer sleeps until the next transition: at t it has ticked, or its next tick lies beyond t
        assert h.spin_until(lambda t_ns=t_ns: h.node._last_tick_ns == t_ns or
                            h.node._last_tick_ns + h.node._timer.timer_period_ns > t_ns), f"no tick due at {t} s"
        assert h.spin_until(lambda n=n_edges: len(edges()) >= n), (t, edges())
        assert len(edges()) == n_edges, (t, edges())
    assert set(evaluated) == {"per"} and len(evaluated) <= 6, evaluated
    assert listed == [], "a tick read the whole fault list"
    monkeypatch.setattr(fi.FaultSchedule, "faults", all_faults)
    assert edges() == [(2 * S, FaultEvent.ACTIVE), (2 * S + S // 4, FaultEvent.INACTIVE), (3 * S, FaultEvent.ACTIVE)]



def test_an_idle_injector_sleeps_until_the_next_transition(h):
    """5,000 faults, none due for 100 s: while sim time runs 2 s in 20 ms steps the timer wakes at most
    every IDLE_PERIOD_S (not at every 10 ms tick period); a fault injected then is still evaluated at
    once, and its window opens with an event at its exact onset."""
    import hil_faults.nodes.fault_injector as fi

    lines = ["faults:"] + [f"  - {{target: imu0, mode: bias, magnitude: 0.1, onset_s: {100 + i}.0}}"
                           for i in range(5000)]
    h.set_time(1.0)
    assert h.call("load_campaign", LoadCampaign.Request(yaml_text="\n".join(lines) + "\n")).accepted
    h.set_time(1.02)
    assert h.spin_until(lambda: h.node._queue.next_ns() == 100 * S)  # the first tick saw every new fault
    ticks = set()
    for k in range(2, 102):
        h.set_time(1.0 + 0.02 * k)
        h.spin_until(lambda: False, timeout=0.005)
        ticks.add(h.node._last_tick_ns)
    assert h.node._timer.timer_period_ns == fi.IDLE_PERIOD_NS
    assert len(ticks) <= 2.0 / fi.IDLE_PERIOD_S + 2, sorted(ticks)  # 100 ticks with a fixed 10 ms timer
    assert h.inject(bias(fault_id="soon", onset_s=3.05, duration_s=1.0)).accepted
    assert h.node._timer.timer_period_ns == h.node._tick_ns  # re-armed for one tick period
    h.set_time(3.1)
    assert h.spin_until(lambda: any(e.fault_id == "soon" and e.event == FaultEvent.ACTIVE for e in h.events))
    [active] = [e for e in h.events if e.fault_id == "soon" and e.event == FaultEvent.ACTIVE]
    assert active.t_ns == int(round(3.05 * S))

def test_a_refused_fault_travels_cut_to_the_fault_limits_and_reasons_end_in_dots():
    m = fault_to_msg(bias())
    for name in STR_FIELDS:
        setattr(m, name, name[0] * 100_000)
    m.param_keys, m.param_values = [f"{i:03d}" + "k" * 1000 for i in range(40)], [float(i) for i in range(40)]
    c = bounded_copy(m)
    assert all(getattr(c, name) == name[0] * MAX_ID_BYTES for name in STR_FIELDS)
    assert c.param_keys == [f"{i:03d}" + "k" * (MAX_NAME_BYTES - 3) for i in range(MAX_PARAMS)]
    assert list(c.param_values) == [float(i) for i in range(MAX_PARAMS)]
    assert (c.magnitude, c.onset_s, c.axes_mask) == (m.magnitude, m.onset_s, m.axes_mask)
    assert cap_reason("x" * 300) == "x" * 197 + "..." and cap_reason("short") == "short"
