"""Fixed-rate sample grids of the slower sensors (magnetometer, barometer).

A sensor sampled "at its own rate by sim stamp" gets times ``t_ns`` exactly ``period_ns`` apart
(the node makes them ``k * period_ns``); its filters assume that spacing, so :class:`UniformGrid`
rejects anything else, across calls too.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hil_sensors.errors import SensorError

__all__ = ["UniformGrid"]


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
