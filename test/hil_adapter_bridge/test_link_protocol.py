"""FPGA link protocol: golden vectors of docs/fpga_link.md, round trips, rejections, error messages."""

from __future__ import annotations

import re
import struct
from pathlib import Path

import numpy as np
import pytest

from hil_adapter_bridge.errors import BridgeError
from hil_adapter_bridge.link import protocol as p

SPEC = Path(__file__).resolve().parents[2] / "src" / "hil_adapter_bridge" / "docs" / "fpga_link.md"
T, C = p.FrameType, p.Chip


def golden() -> dict[str, bytes]:
    text = SPEC.read_text()
    blocks = re.findall(r"<!-- golden: (\w+) -->\s*```hex\n(.*?)```", text, flags=re.S)
    return {name: bytes.fromhex(body.replace("\n", " ")) for name, body in blocks}


FAULT = p.LinkFault("imu0-open-1", "imu0", "open",
                    params={"line": 1.0, "byte_offset": 1.0, "byte_count": 2.0, "bit_mask": 15.0},
                    onset_s=2.0, duration_s=0.5, seed=42)

EXPECTED = {
    "heartbeat": (T.HEARTBEAT, C.LINK, 0, 0, p.Heartbeat(0x12345678, 1000, p.Role.HOST)),
    "register_image_ist8310": (T.REGISTER_IMAGE, C.IST8310, 7, 1_000_000_000, p.afe_mag([20e-6, -5e-6, 42e-6], 25.5)),
    "register_image_ms5611": (T.REGISTER_IMAGE, C.MS5611, 8, 1_000_000_000,
                              p.RegisterImage(p.afe_baro(101325.0, 20.07).entries
                                              + ((0x00A2, (40127).to_bytes(2, "big")),))),
    "fifo_append_icm20689": (T.FIFO_APPEND, C.ICM20689, 9, 1_000_125_000,
                             p.FifoAppend(125000, 250000, 35.0,
                                          np.array([[0.01, -0.02, 0.5], [0.011, -0.021, 0.501]]),
                                          np.array([[0.1, 0.2, -9.80665]]))),
    "uart_tx_ubx": (T.UART_TX, C.UBX_M8N, 10, 1_000_200_000, p.UartBytes(38400, bytes.fromhex("b5620a0400000e34"))),
    "fault_masks": (T.FAULT_MASKS, C.ICM20689, 11, 1_000_200_000, p.FaultMasks(3, 0, 1, (FAULT,))),
    "time_sync": (T.TIME_SYNC, C.LINK, 12, 1_000_250_000, p.TimeSync(5_000_000_000, 1.0)),
    "actuator_capture": (T.ACTUATOR_CAPTURE, C.LINK, 3, 1_000_300_000, p.ActuatorCapture((1000, 1500, 1500, 2000), 2500)),
    "link_status": (T.LINK_STATUS, C.LINK, 4, 1_000_300_000,
                    p.LinkStatus(0xCAFEF00D, dict(zip(p.LINK_COUNTERS, (100, 97, 1, 1, 1, 1, 0, 0, 20, 99),
                                                      strict=True)))),
    "uart_rx_ubx": (T.UART_RX, C.UBX_M8N, 5, 1_000_300_000, p.UartBytes(38400, bytes.fromhex("b5620a0400000e34"))),
    "raw_transfer": (T.RAW_TRANSFER, C.ICM20689, 6, 1_000_300_000,
                     p.RawTransfer(p.Bus.SPI, 1, bytes.fromhex("0098"), bytes.fromhex("0098"))),
}


def test_the_spec_lists_a_golden_vector_for_every_frame_type():
    vectors = golden()
    assert set(vectors) == set(EXPECTED)
    assert {EXPECTED[k][0] for k in vectors} == set(p.FrameType)


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_encoding_reproduces_the_golden_vector(name):
    ftype, chip, seq, t_ns, payload = EXPECTED[name]
    assert p.encode_datagram(ftype, payload.encode(), chip=chip, seq=seq, t_ns=t_ns) == golden()[name]


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_decoding_the_golden_vector_gives_the_listed_values(name):
    ftype, chip, seq, t_ns, payload = EXPECTED[name]
    frame = p.decode_datagram(golden()[name])
    assert (frame.frame_type, frame.chip, frame.instance, frame.seq, frame.t_ns) == (ftype, chip, 0, seq, t_ns)
    decoded = p.decode_payload(frame)
    assert type(decoded) is type(payload)
    assert decoded.encode() == payload.encode()


def test_header_fields_sit_at_the_documented_offsets():
    d = golden()["register_image_ist8310"]
    assert d[0:4] == b"HILF" and d[4] == 1 and d[5] == 0x01 and d[6] == 2 and d[7] == 0
    assert struct.unpack_from("<I", d, 8)[0] == 7
    assert struct.unpack_from("<Q", d, 12)[0] == 1_000_000_000
    assert struct.unpack_from("<H", d, 20)[0] == len(d) - 28
    assert struct.unpack_from("<I", d, 24)[0] == p.crc32(d[:24] + d[28:])


def test_crc32_is_the_ieee_one():
    assert p.crc32(b"123456789") == 0xCBF43926


def test_fixed_point_values_round_to_the_lsb_and_saturate():
    fa = p.FifoAppend(125000, 250000, 20.0, np.array([[1e6, -1e6, 1.2345674e-3]]), np.zeros((0, 3)))
    back = p.FifoAppend.decode(fa.encode())
    assert back.gyro_frd_radps[0, 0] == pytest.approx((2**31 - 1) * 1e-6)
    assert back.gyro_frd_radps[0, 1] == pytest.approx(-(2**31) * 1e-6)
    assert back.gyro_frd_radps[0, 2] == pytest.approx(1.235e-3, abs=1e-9)
    img = p.afe_mag([1e-5, 2e-5, -3e-5], -12.3456)
    assert img.int32_at(p.AFE_MAG_Z_NT) == -30000
    assert img.int32_at(p.AFE_MAG_TEMP_MDEGC) == -12346


def test_round_trip_of_a_full_chip_rate_batch_keeps_every_sample_within_half_an_lsb():
    rng = np.random.default_rng(1)
    n = p.FifoAppend.max_samples()
    g, a = rng.normal(0, 3, (n * 2 // 3, 3)), rng.normal(0, 30, (n - n * 2 // 3, 3))
    fa = p.FifoAppend(125000, 250000, 41.5, g, a)
    frame = p.decode_datagram(p.encode_datagram(T.FIFO_APPEND, fa.encode(), chip=C.ICM20689, seq=1))
    back = p.decode_payload(frame)
    assert np.max(np.abs(back.gyro_frd_radps - g)) <= 0.5e-6 + 1e-12
    assert np.max(np.abs(back.accel_frd_mps2 - a)) <= 0.5e-6 + 1e-12
    assert back.temp_degc == pytest.approx(41.5)


def test_a_long_fault_list_is_split_into_parts_that_each_fit_a_datagram():
    faults = [p.LinkFault(f"fault-{i:03d}", "imu0", "noise", 1e-3, {"ber": 1e-3, "line": 1.0}, seed=i)
              for i in range(40)]
    parts = p.split_fault_masks(9, faults)
    assert len(parts) > 1
    assert all(len(m.encode()) <= p.MAX_PAYLOAD for m in parts)
    assert [m.part for m in parts] == list(range(len(parts))) and {m.parts for m in parts} == {len(parts)}
    back = [f for m in parts for f in p.FaultMasks.decode(m.encode()).faults]
    assert back == faults


def test_an_empty_fault_list_still_makes_one_frame_that_clears():
    (only,) = p.split_fault_masks(4, [])
    assert p.FaultMasks.decode(only.encode()).faults == ()


@pytest.mark.parametrize(("mutate", "reason"), [
    (lambda d: d[:27], "short"),
    (lambda d: b"HILG" + d[4:], "magic"),
    (lambda d: d[:4] + b"\x02" + d[5:], "version"),
    (lambda d: d + b"\x00", "length"),
    (lambda d: d[:-1] + bytes([d[-1] ^ 0x01]), "crc"),
])
def test_a_bad_datagram_is_rejected_with_its_reason(mutate, reason):
    frame, why = p.check_datagram(mutate(golden()["heartbeat"]))
    assert frame is None and why == reason


def test_an_unknown_frame_type_with_a_valid_crc_is_rejected_as_type():
    d = bytearray(golden()["heartbeat"])
    d[5] = 0x7E
    d[24:28] = struct.pack("<I", p.crc32(bytes(d[:24]) + bytes(d[28:])))
    assert p.check_datagram(bytes(d)) == (None, "type")
    with pytest.raises(BridgeError, match="frame type must be one of"):
        p.decode_datagram(bytes(d))


def test_a_truncated_payload_with_a_valid_crc_raises_naming_the_frame():
    body = p.FifoAppend(125000, 250000, 20.0, np.zeros((4, 3)), np.zeros((2, 3))).encode()[:-5]
    frame = p.decode_datagram(p.encode_datagram(T.FIFO_APPEND, body, chip=C.ICM20689))
    with pytest.raises(BridgeError, match="FIFO_APPEND payload length"):
        p.decode_payload(frame)


def test_encoding_refuses_out_of_range_fields_with_the_allowed_values():
    with pytest.raises(BridgeError, match=r"payload length = 1445 .*0..1444"):
        p.encode_datagram(T.UART_TX, bytes(1445))
    with pytest.raises(BridgeError, match="chip = 9"):
        p.encode_datagram(T.UART_TX, b"", chip=9)
    with pytest.raises(BridgeError, match="pwm width"):
        p.ActuatorCapture((70000,)).encode()
    with pytest.raises(BridgeError, match="sample value = nan"):
        p.afe_baro(float("nan"), 20.0)
