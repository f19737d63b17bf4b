"""Fixed-rate sample grids of the slower sensors (magnetometer, barometer), and truth at their times.

A sensor sampled "at its own rate by sim stamp" gets times ``t_ns`` exactly ``period_ns`` apart
(the node makes them ``k * period_ns``); its filters assume that spacing, so :class:`UniformGrid`
rejects anything else, across calls too.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hil_sensors.errors import SensorError
from hil_sensors.models.stages import interp_sorted

__all__ = ["UniformGrid", "truth_fields"]

FloatArray = NDArray[np.float64]


class UniformGrid:
    """Checks that successive batches of sample times continue one grid of ``rate_hz``."""

    def __init__(self, rate_hz: float, owner: str) -> None:
        if not rate_hz > 0:
            raise SensorError(f"{owner}: rate_hz must be > 0, got {rate_hz}")
        self.rate_hz = float(rate_hz)
        self.period_ns = int(round(1e9 / rate_hz))
        self.owner = owner
        self._last: int | None = None

    def check(self, t_ns: ArrayLike) -> NDArray[np.int64]:
        t = np.atleast_1d(np.asarray(t_ns, dtype=np.int64))
        if t.shape[0] == 0:
            raise SensorError(f"{self.owner}: t_ns: give at least one sample time")
        steps = np.diff(t)
        if np.any(steps != self.period_ns) or (self._last is not None and int(t[0]) - self._last != self.period_ns):
            raise SensorError(f"{self.owner}: t_ns: sample times must be {self.period_ns} ns apart "
                              f"(rate {self.rate_hz} Hz), continuing the previous call")
        self._last = int(t[-1])
        return t


def truth_fields(truth: Any, t_ns: NDArray[np.int64], names: Sequence[str]) -> dict[str, FloatArray]:
    """The named fields of ``truth.interp(t_ns)`` (to rounding), computed for those fields only:
    ``TruthBatch.interp`` interpolates all twenty fields (most of a slow sensor's cost).

    Linear fields use :func:`~hil_sensors.models.stages.interp_sorted` (a sample time returns its sample
    exactly, so a value does not depend on the batching); the quaternion is ``TruthBatch.interp``'s
    normalised lerp between the neighbours at or before and after ``t`` (the second in the first's
    hemisphere). ``t_ns`` must lie inside the truth's time span.
    """
    t = np.ascontiguousarray(t_ns, dtype=np.int64)
    if t.shape[0] and (t[0] < truth.t_ns[0] or t[-1] > truth.t_ns[-1]):
        raise SensorError(f"truth: must cover the sample times [{int(t[0])}, {int(t[-1])}] ns")
    out: dict[str, FloatArray] = {}
    for name in names:
        if name == "quat_wxyz":
            ts = truth.t_ns
            i0 = np.clip(np.searchsorted(ts, t, side="right") - 1, 0, ts.shape[0] - 1)
            i1 = np.minimum(i0 + 1, ts.shape[0] - 1)
            dt = (ts[i1] - ts[i0]).astype(np.float64)
            w = np.where(i1 > i0, (t - ts[i0]).astype(np.float64) / np.where(dt > 0, dt, 1.0), 0.0)
            q0, q1 = truth.quat_wxyz[i0], truth.quat_wxyz[i1]
            sign = np.where(np.sum(q0 * q1, axis=1, keepdims=True) < 0.0, -1.0, 1.0)
            q = q0 + w[:, None] * (sign * q1 - q0)
            out[name] = q / np.linalg.norm(q, axis=1, keepdims=True)
        elif name in ("lon_deg", "on_ground", "euler_rpy_rad", "t_ns"):
            raise SensorError(f"names: {name!r} is not interpolated linearly here; use truth.interp")
        else:
            out[name] = interp_sorted(t, truth.t_ns, getattr(truth, name))
    return out
