"""Bus faults of eq. 23-25: bit-exact open/short, noise at a bit-error rate, determinism."""

from __future__ import annotations

import numpy as np
import pytest

from hil_faults.errors import FaultError
from hil_faults.models.communication import apply_bus_faults, bits_to_bytes, bytes_to_bits
from hil_faults.models.fault import FaultCase

T0 = 5_000_000_000
DATA = bytes(range(0x10, 0x30))  # 32 bytes


def bus(mode: str, magnitude: float = 0.0, **params: float) -> FaultCase:
    return FaultCase(fault_id=f"{mode}", target="imu0", layer="communication", mode=mode,
                     magnitude=magnitude, params=params, onset_s=5.0, duration_s=1.0, seed=21).validate()


def test_open_circuit_forces_the_selected_bits_to_zero():
    out, flips, ids = apply_bus_faults(DATA, [bus("open", byte_offset=4, byte_count=2)], T0, "miso")
    x = np.frombuffer(DATA, np.uint8)
    assert out[4] == 0 and out[5] == 0
    np.testing.assert_array_equal(np.delete(out, [4, 5]), np.delete(x, [4, 5]))
    np.testing.assert_array_equal(flips, out ^ x)
    assert ids == ["open"]


def test_short_circuit_forces_the_selected_bits_to_one_on_a_mask():
    out, _, _ = apply_bus_faults(DATA, [bus("short", bit_mask=0x81)], T0, "sda")
    x = np.frombuffer(DATA, np.uint8)
    np.testing.assert_array_equal(out, x | 0x81)


def test_open_on_a_whole_line_zeroes_every_byte_and_other_lines_are_untouched():
    f = bus("open", line=1)  # miso
    out, _, _ = apply_bus_faults(DATA, [f], T0, "miso")
    assert not out.any()
    out2, flips2, ids2 = apply_bus_faults(DATA, [f], T0, "mosi")
    assert bytes(out2) == DATA and not flips2.any() and ids2 == []


def test_faults_outside_their_window_do_nothing():
    f = bus("short")
    for t in (T0 - 1, T0 + 1_000_000_000):
        out, flips, ids = apply_bus_faults(DATA, [f], t, "miso")
        assert bytes(out) == DATA and not flips.any() and ids == []


def test_noise_flips_bits_at_the_bit_error_rate_within_a_binomial_bound():
    ber = 0.01
    f = bus("noise", ber=ber)
    data = np.zeros(4096, np.uint8)
    flips = sum(int(np.unpackbits(apply_bus_faults(data, [f], T0 + i * 1000, "tx")[1]).sum())
                for i in range(20))
    n = 20 * 4096 * 8
    mean, sd = n * ber, np.sqrt(n * ber * (1 - ber))
    assert abs(flips - mean) < 5 * sd


def test_noise_only_touches_the_selected_bits_and_uses_the_magnitude_when_ber_is_absent():
    f = bus("noise", 0.5, byte_offset=8, byte_count=4, bit_mask=0x0F)
    out, flips, _ = apply_bus_faults(DATA, [f], T0, "udp")
    assert not np.delete(flips, range(8, 12)).any()
    assert not (flips[8:12] & 0xF0).any() and flips[8:12].any()


def test_noise_is_deterministic_from_seed_and_transfer_time():
    f = bus("noise", ber=0.2)
    a = apply_bus_faults(DATA, [f], T0 + 123, "miso")[0]
    b = apply_bus_faults(bytearray(DATA), [f], T0 + 123, "miso")[0]
    c = apply_bus_faults(DATA, [f], T0 + 124, "miso")[0]
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_eq_27_order_noise_then_open_then_short():
    faults = [bus("short", bit_mask=0x01), bus("open"), bus("noise", ber=0.5)]
    out, _, ids = apply_bus_faults(DATA, faults, T0, "miso")
    assert (out == 0x01).all()
    assert ids == ["noise", "open", "short"]


def test_bit_array_helpers_round_trip_in_both_orders():
    for order in ("big", "little"):
        bits = bytes_to_bits(DATA, order)
        assert bits.size == 8 * len(DATA)
        assert bytes(bits_to_bytes(bits, order)) == DATA
    assert bytes_to_bits(b"\x80")[0] == 1 and bytes_to_bits(b"\x80", "little")[7] == 1


def test_unknown_line_is_refused():
    with pytest.raises(FaultError, match="unknown bus line 'can'"):
        apply_bus_faults(DATA, [], T0, "can")
