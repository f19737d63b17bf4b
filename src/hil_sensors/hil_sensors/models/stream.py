"""Binding a model to its random generator.

A model takes ``rng`` on every ``measure`` call (the contract), but its random stages need
streams of their own that survive from call to call, so that batch-by-batch and whole-flight runs
draw the same numbers. :class:`StreamBinder` spawns those streams from the generator of the first
call (``Generator.spawn``: child seed sequences, the parent's own stream is not consumed) and
rejects a different generator later, which would otherwise be silently ignored.
"""

from __future__ import annotations

import numpy as np

from hil_sensors.errors import SensorError

__all__ = ["StreamBinder"]


class StreamBinder:
    """Remembers the generator a model was first called with."""

    def __init__(self, owner: str) -> None:
        self.owner = owner
        self._rng: np.random.Generator | None = None

    @property
    def bound(self) -> bool:
        return self._rng is not None

    def bind(self, rng: np.random.Generator) -> bool:
        """True on the first call (the caller builds its stages now), False after; raises on a new rng."""
        if not isinstance(rng, np.random.Generator):
            raise SensorError(f"{self.owner}: rng must be a numpy.random.Generator, got {type(rng).__name__}")
        if self._rng is None:
            self._rng = rng
            return True
        if rng is not self._rng:
            raise SensorError(
                f"{self.owner}: rng must be the same Generator on every call (the model keeps streams "
                "spawned from the first one); build a new model for a new seed"
            )
        return False
