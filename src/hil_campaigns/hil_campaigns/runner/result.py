"""What a run returns (:class:`RunResult`) and the wall-time accounting per stage (:class:`StageClock`)."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = ["Progress", "RunResult", "StageClock"]

Progress = Callable[[str, float, float], None]
"""``progress(stage, done_s, total_s)``: sim seconds done of the run's total, after each step."""


@dataclass
class RunResult:
    """What one run produced (``sim_s`` sim seconds in ``wall_s`` wall seconds)."""

    bag_path: Path
    mode: str
    campaign: str
    seed: int
    sim_s: float
    wall_s: float
    messages: int
    faults: int
    topics: dict[str, int] = field(default_factory=dict)
    stages: dict[str, float] = field(default_factory=dict)  # wall seconds per stage

    @property
    def real_time_factor(self) -> float:
        return self.sim_s / self.wall_s if self.wall_s > 0 else math.inf

    def summary(self) -> str:
        """The one-line summary ``hil run`` prints."""
        return (f"bag {self.bag_path}: {self.messages} messages on {len(self.topics)} topics, "
                f"{self.sim_s:g} s sim in {self.wall_s:.2f} s wall ({self.real_time_factor:.3g}x real time), "
                f"{self.faults} faults, mode {self.mode}, seed {self.seed}")


class StageClock:
    """Accumulates wall time per stage: ``with clock("dynamics"): ...``."""

    def __init__(self) -> None:
        self.stages: dict[str, float] = {}

    def __call__(self, stage: str) -> _Timer:
        return _Timer(self, stage)


class _Timer:
    def __init__(self, clock: StageClock, stage: str) -> None:
        self.clock, self.stage = clock, stage

    def __enter__(self) -> None:
        self.t0 = time.perf_counter()

    def __exit__(self, *exc: Any) -> None:
        self.clock.stages[self.stage] = self.clock.stages.get(self.stage, 0.0) + time.perf_counter() - self.t0
