"""IMU model: accelerometer and gyroscope (FPGA paper eq. 6-7, 11), die temperature, chip rates.

``ImuModel.measure(truth, t_ns, rng) -> ImuSample`` for publish times ``t_ns (N,)`` (1 kHz by
default). Inside, the chip runs its own sample clocks from sim time 0 (gyro ODR 8 kHz, accel ODR
4 kHz for the ICM-20689): the chip samples of publish sample ``k`` are those with times in
``(t_{k-1}, t_k]`` (``(t_0 - 1/rate, t_0]`` for the first). Truth (1 kHz) is brought to the chip
times by linear interpolation of the body quantities (chip samples before the first truth sample
hold it), then each quantity runs through its :class:`MeasurementChain` at its chip rate:

- gyro: ``u_g = C_g w + b_g + e_g`` (eq. 7);
- accel: ``u_a = C_a a + b_a + e_a`` (eq. 6) with the specific force at the IMU,
  ``a = f_cg + w x (w x d) + w' x d`` (eq. 11, ``f_cg`` the truth's specific force at the CG);
- die temperature: first-order lag to the ambient temperature + self-heating at the publish
  times, linearly interpolated to the chip times for the temperature coefficients; its reading is
  a 1-axis chain at the publish rate.

The published 1 kHz value is the mean of the chip samples in the period that the faults deliver
(valid); the chip-rate samples themselves (for ``hil_msgs/ImuBatch`` and the chip emulator) are in
``ImuSample.chip``. FRD body axes of the sensor (the sensor frame is the body frame; the board
rotation is the chip emulator's business).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hil_faults.models.fault import FaultCase
from hil_sensors.errors import SensorError
from hil_sensors.models.chain import DieTemperature, Labels, MeasurementChain, attach_faults
from hil_sensors.models.config import ChainConfig, ImuConfig
from hil_sensors.models.stages import _jit, interp_sorted
from hil_sensors.models.stream import StreamBinder

__all__ = ["ImuChipData", "ImuModel", "ImuSample", "ImuValues", "interp_columns"]

FloatArray = NDArray[np.float64]


def interp_columns(t_query: NDArray[np.int64], t_src: NDArray[np.int64], values: FloatArray) -> FloatArray:
    """Linear interpolation of ``values (M,)``/``(M, k)`` from sorted ``t_src`` to sorted ``t_query``.

    Outside ``t_src`` the end values are held; a query on a source time returns it exactly.
    """
    return interp_sorted(t_query, t_src, values)


@dataclass(frozen=True, eq=False)
class ImuValues:
    """Published IMU values, shapes ``(N, 3)`` / ``(N,)``, sensor FRD axes."""

    accel_frd_mps2: FloatArray
    gyro_frd_radps: FloatArray
    temp_degc: FloatArray


@dataclass(frozen=True, eq=False)
class ImuChipData:
    """Chip-rate samples; publish sample ``k`` owns ``gyro_*[gyro_offsets[k]:gyro_offsets[k+1]]``."""

    gyro_t_ns: NDArray[np.int64]
    gyro_clean: FloatArray
    gyro_faulted: FloatArray
    gyro_valid: NDArray[np.bool_]
    gyro_offsets: NDArray[np.int64]
    accel_t_ns: NDArray[np.int64]
    accel_clean: FloatArray
    accel_faulted: FloatArray
    accel_valid: NDArray[np.bool_]
    accel_offsets: NDArray[np.int64]


@dataclass(frozen=True, eq=False)
class ImuSample:
    """N published IMU samples with their chip-rate content."""

    t_ns: NDArray[np.int64]
    clean: ImuValues
    faulted: ImuValues
    valid: NDArray[np.bool_]
    accel_valid: NDArray[np.bool_]
    gyro_valid: NDArray[np.bool_]
    labels: Labels
    chip: ImuChipData

    def __len__(self) -> int:
        return int(self.t_ns.shape[0])

    def chip_samples(self, k: int) -> tuple[FloatArray, FloatArray, int]:
        """Faulted chip samples of publish sample ``k``: ``(gyro (n, 3), accel (m, 3), t0_ns)``.

        Samples a fault made undeliverable (valid False) are NaN.
        """
        c = self.chip
        g0, g1 = int(c.gyro_offsets[k]), int(c.gyro_offsets[k + 1])
        a0, a1 = int(c.accel_offsets[k]), int(c.accel_offsets[k + 1])
        g = np.where(c.gyro_valid[g0:g1, None], c.gyro_faulted[g0:g1], np.nan)
        a = np.where(c.accel_valid[a0:a1, None], c.accel_faulted[a0:a1], np.nan)
        t0 = int(c.gyro_t_ns[g0]) if g1 > g0 else int(self.t_ns[k])
        return g, a, t0

    @classmethod
    def concat(cls, parts: Sequence[ImuSample]) -> ImuSample:
        def cat(get: Any) -> NDArray[Any]:
            return np.concatenate([get(p) for p in parts])

        def offsets(name: str) -> NDArray[np.int64]:
            out = [np.zeros(1, dtype=np.int64)]
            base = 0
            for p in parts:
                o = getattr(p.chip, name)
                out.append(o[1:] - o[0] + base)
                base += int(o[-1] - o[0])
            return np.concatenate(out)

        def values(which: str) -> ImuValues:
            return ImuValues(cat(lambda p: getattr(p, which).accel_frd_mps2), cat(lambda p: getattr(p, which).gyro_frd_radps),
                             cat(lambda p: getattr(p, which).temp_degc))

        chip = ImuChipData(
            cat(lambda p: p.chip.gyro_t_ns), cat(lambda p: p.chip.gyro_clean), cat(lambda p: p.chip.gyro_faulted),
            cat(lambda p: p.chip.gyro_valid), offsets("gyro_offsets"), cat(lambda p: p.chip.accel_t_ns),
            cat(lambda p: p.chip.accel_clean), cat(lambda p: p.chip.accel_faulted), cat(lambda p: p.chip.accel_valid),
            offsets("accel_offsets"),
        )
        return cls(cat(lambda p: p.t_ns), values("clean"), values("faulted"), cat(lambda p: p.valid),
                   cat(lambda p: p.accel_valid), cat(lambda p: p.gyro_valid), Labels.concat([p.labels for p in parts]),
                   chip)


def _segment_mean_kernel(x: FloatArray, ok: NDArray[np.bool_], masked: bool, offsets: NDArray[np.int64]
                         ) -> tuple[FloatArray, NDArray[np.bool_]]:
    """Per segment, the sums of the ``ok`` rows of ``x (M, 3)`` left to right, divided by their count;
    the three columns in registers (an accumulator array ran ~2x slower). Without ``masked`` every row
    is ok (``ok`` is not read): the same sums and counts, without the test per row."""
    n = offsets.shape[0] - 1
    mean = np.full((n, 3), np.nan)
    has = np.zeros(n, dtype=np.bool_)
    for s in range(n):
        cnt = 0
        a0 = a1 = a2 = 0.0
        for i in range(offsets[s], offsets[s + 1]):
            if not masked or ok[i]:
                cnt += 1
                a0 += x[i, 0]
                a1 += x[i, 1]
                a2 += x[i, 2]
        if cnt > 0:
            has[s] = True
            mean[s, 0] = a0 / cnt
            mean[s, 1] = a1 / cnt
            mean[s, 2] = a2 / cnt
    return mean, has


_segment_mean_loop = _jit(_segment_mean_kernel)


def _grid_times_kernel(out: NDArray[np.int64], i0: int, dt: int) -> None:
    """``out[i] = (i0 + i) dt``: the chip sample times, written in place."""
    for i in range(out.shape[0]):
        out[i] = (i0 + i) * dt


_grid_times_loop = _jit(_grid_times_kernel)
_NO_MASK = np.ones(0, dtype=np.bool_)


def _segment_mean(x: FloatArray, ok: NDArray[np.bool_], offsets: NDArray[np.int64]) -> tuple[FloatArray, NDArray[np.bool_]]:
    """Mean of the rows with ``ok`` in each segment ``offsets[k]:offsets[k+1]`` of ``x (M, 3)`` (NaN if none).

    Each segment is summed on its own, left to right, so the result does not depend on how the
    samples were batched.
    """
    return _segment_mean_loop(np.ascontiguousarray(x, dtype=np.float64), np.ascontiguousarray(ok, dtype=np.bool_),
                              True, np.ascontiguousarray(offsets, dtype=np.int64))


def _clean_and_faulted_means(clean: FloatArray, faulted: FloatArray, valid: NDArray[np.bool_],
                             offsets: NDArray[np.int64]) -> tuple[FloatArray, FloatArray, NDArray[np.bool_]]:
    """Segment means of the clean and faulted chip samples; once when a fault-free chain gave one array."""
    mean_c, has_c = _segment_mean_loop(np.ascontiguousarray(clean, dtype=np.float64), _NO_MASK, False,
                                       np.ascontiguousarray(offsets, dtype=np.int64))
    if faulted is clean and bool(np.all(valid)):
        return mean_c, mean_c.copy(), has_c
    mean_f, has_f = _segment_mean(faulted, valid, offsets)
    return mean_c, mean_f, has_f


def _segment_any(active: NDArray[np.bool_], offsets: NDArray[np.int64]) -> NDArray[np.bool_]:
    """``active (F, M)`` -> ``(F, N)``: true where any chip sample of the segment is active (each active
    chip sample marks the segment holding it; samples past ``offsets[-1]`` belong to none)."""
    n = offsets.shape[0] - 1
    out = np.zeros((active.shape[0], n), dtype=bool)
    if not active.any():  # the usual batch: no fault acts
        return out
    for row, hit in zip(out, active, strict=True):
        idx = np.flatnonzero(hit)
        if idx.size:
            seg = np.searchsorted(offsets, idx[idx < offsets[-1]], side="right") - 1
            row[seg] = True
    return out


class ImuModel:
    """One IMU instance (accel + gyro + die temperature); see the module docstring."""

    def __init__(self, cfg: ImuConfig, instance: str = "imu0", faults: Sequence[FaultCase] = ()) -> None:
        self.cfg = cfg
        self.instance = instance
        self.rate_hz = cfg.rate_hz
        self.period_ns = int(round(1e9 / cfg.rate_hz))
        self.gyro_dt_ns = int(round(1e9 / cfg.gyro.odr_hz))
        self.accel_dt_ns = int(round(1e9 / cfg.accel.odr_hz))
        self.lever_arm_frd_m = np.asarray(cfg.lever_arm_frd_m, dtype=float)
        self._lever = bool(np.any(self.lever_arm_frd_m != 0.0))  # eq. 11's lever-arm terms needed
        t = cfg.temperature
        self._temp_cfg = ChainConfig.ideal("temperature", 1, noise_density=(t.noise_degc / np.sqrt(cfg.rate_hz),),
                                           lsb=(t.lsb_degc,))
        self._faults: list[FaultCase] = list(faults)
        self._binder = StreamBinder(f"ImuModel({instance})")
        self._gyro: MeasurementChain | None = None
        self._accel: MeasurementChain | None = None
        self._temp_chain: MeasurementChain | None = None
        self._die: DieTemperature | None = None
        self._last_t: int | None = None
        self._last_die: tuple[int, float] | None = None

    # ------------------------------------------------------------------ setup
    def _bind(self, rng: np.random.Generator) -> None:
        if not self._binder.bind(rng):
            return
        g_rng, a_rng, die_rng, t_rng = rng.spawn(4)
        self._gyro = MeasurementChain(self.cfg.gyro.chain, self.cfg.gyro.odr_hz, g_rng)
        self._accel = MeasurementChain(self.cfg.accel.chain, self.cfg.accel.odr_hz, a_rng)
        self._die = DieTemperature(self.cfg.temperature, die_rng)
        self._temp_chain = MeasurementChain(self._temp_cfg, self.rate_hz, t_rng, input_is_temperature=True)
        self.set_faults(self._faults)

    def set_faults(self, faults: Sequence[FaultCase]) -> None:
        """Replace the fault list (FaultCase objects; those not aimed at this instance are ignored)."""
        self._faults = list(faults)
        for chain in (self._gyro, self._accel, self._temp_chain):
            if chain is not None:
                attach_faults(chain, self._faults, self.instance)

    @property
    def accel_variance(self) -> FloatArray:
        """Per-axis variance of the published accel [(m/s^2)^2] (for sensor_msgs/Imu covariances)."""
        return self.cfg.accel.chain.white_variance(self.rate_hz)

    @property
    def gyro_variance(self) -> FloatArray:
        return self.cfg.gyro.chain.white_variance(self.rate_hz)

    # ------------------------------------------------------------------ measurement
    @staticmethod
    def _chip_range(lower: int, upper: int, dt: int) -> tuple[int, int]:
        """``(i0, count)`` of the chip samples ``i dt`` in ``(lower, upper]`` (none before time 0)."""
        i0 = max(0, lower // dt + 1)
        return i0, max(0, upper // dt - i0 + 1)

    @staticmethod
    def _offsets(tc: NDArray[np.int64], t: NDArray[np.int64], dt: int) -> NDArray[np.int64]:
        """CSR offsets (N+1,): chip samples (grid ``i dt``) at or before each publish time."""
        out = np.zeros(t.shape[0] + 1, dtype=np.int64)
        if tc.shape[0]:
            tail = out[1:]
            np.add(t // dt, 1 - int(tc[0]) // dt, out=tail)  # then clipped to [0, len(tc)] (np.clip's wrappers cost more)
            np.maximum(tail, 0, out=tail)
            np.minimum(tail, tc.shape[0], out=tail)
        return out

    def measure(self, truth: Any, t_ns: ArrayLike, rng: np.random.Generator) -> ImuSample:
        """IMU samples at publish times ``t_ns (N,)`` from a TruthBatch covering them."""
        self._bind(rng)
        assert self._gyro and self._accel and self._die and self._temp_chain
        t = np.atleast_1d(np.asarray(t_ns, dtype=np.int64))
        if t.shape[0] == 0:
            raise SensorError("t_ns: give at least one publish time")
        if bool((t[1:] <= t[:-1]).any()) or (self._last_t is not None and t[0] <= self._last_t):
            raise SensorError("t_ns: publish times must be strictly increasing across calls")
        if len(truth) == 0 or t[-1] > truth.t_ns[-1]:
            raise SensorError(f"truth: must cover the sample times up to {int(t[-1])} ns "
                              f"(last truth sample at {int(truth.t_ns[-1]) if len(truth) else None})")
        lower = int(t[0]) - self.period_ns if self._last_t is None else self._last_t
        self._last_t = int(t[-1])
        g0, ng = self._chip_range(lower, int(t[-1]), self.gyro_dt_ns)
        a0, na = self._chip_range(lower, int(t[-1]), self.accel_dt_ns)
        # One block for the chip times and the clean chip samples (views of it): numpy asks for huge pages
        # for a large block, where separate arrays under ~4 MB are faulted in 4 KiB page by page.
        block = np.empty(4 * ng + 4 * na)
        gyro_clean = block[:3 * ng].reshape(ng, 3)
        accel_clean = block[3 * ng:3 * (ng + na)].reshape(na, 3)
        tg = block[3 * (ng + na):4 * ng + 3 * na].view(np.int64)
        ta = block[4 * ng + 3 * na:].view(np.int64)
        _grid_times_loop(tg, g0, self.gyro_dt_ns)
        _grid_times_loop(ta, a0, self.accel_dt_ns)
        g_off = self._offsets(tg, t, self.gyro_dt_ns)
        a_off = self._offsets(ta, t, self.accel_dt_ns)

        # truth at the chip times (eq. 11 at the truth rate, then interpolated)
        w = truth.omega_frd_radps
        d = self.lever_arm_frd_m
        accel_imu = truth.specific_force_frd_mps2
        if self._lever:
            accel_imu = accel_imu + np.cross(w, np.cross(w, d)) + np.cross(truth.alpha_frd_radps2, d)
        # die temperature at the publish times (exact lag for any spacing), interpolated to the chip times
        ambient = interp_columns(t, truth.t_ns, truth.ambient_temp_degc)
        die_pub = self._die.true(ambient, t)
        if self._last_die is not None:  # the last publish time of the previous call, then this call's
            t_ext = np.empty(t.shape[0] + 1, dtype=np.int64)
            d_ext = np.empty(t.shape[0] + 1)
            t_ext[0], d_ext[0] = self._last_die
            t_ext[1:] = t
            d_ext[1:] = die_pub
        else:
            t_ext, d_ext = t, die_pub
        self._last_die = (int(t[-1]), float(die_pub[-1]))

        # truth and die temperature interpolated to the chip times inside each chain's compiled pass
        g = self._gyro.run_resampled(truth.t_ns, w, tg, t_ext, d_ext, clean_out=gyro_clean)
        a = self._accel.run_resampled(truth.t_ns, accel_imu, ta, t_ext, d_ext, clean_out=accel_clean)
        temp = self._temp_chain.run(die_pub[:, None], t)

        gyro_c, gyro_f, g_ok = _clean_and_faulted_means(g.clean, g.faulted, g.valid, g_off)
        accel_c, accel_f, a_ok = _clean_and_faulted_means(a.clean, a.faulted, a.valid, a_off)
        labels = Labels.merge([
            Labels(g.labels.fault_ids, g.labels.modes, _segment_any(g.labels.active, g_off)),
            Labels(a.labels.fault_ids, a.labels.modes, _segment_any(a.labels.active, a_off)),
            temp.labels,
        ])
        chip = ImuChipData(tg, g.clean, g.faulted, g.valid, g_off, ta, a.clean, a.faulted, a.valid, a_off)
        return ImuSample(
            t_ns=t,
            clean=ImuValues(accel_c, gyro_c, temp.clean[:, 0]),
            faulted=ImuValues(accel_f, gyro_f, np.where(temp.valid, temp.faulted[:, 0], np.nan)),
            valid=g_ok | a_ok,
            accel_valid=a_ok,
            gyro_valid=g_ok,
            labels=labels,
            chip=chip,
        )
