"""A campaign's ``record`` key: what the recording pass writes into the bag (the schema and the topic choice).

``record: {profile, truth_rate_hz, compression}``:

* ``profile: full`` (the default): every topic, as every bag was before this key existed (byte for byte);
* ``profile: dataset``: what a fault detector is trained and tested on, nothing else: the faulted
  sensor topics (``imu``, ``mag``, ``pressure``, ``temperature``, ``fix``, ``vel``, ``status``), the
  per-sample labels, ``/hil/faults/*``, the DUT's ``/hil/actuators`` and ``/hil/dut/*`` (closed
  loop) and ``/hil/truth``. Dropped: the clean twins (``*_clean``), the IMU's chip-rate
  ``batch`` and the raw bus frames (``/hil/bridge/raw``) (:data:`DATASET_DROPPED`);
* ``truth_rate_hz`` (dataset profile only): ``/hil/truth`` at this rate, every k-th physics step
  (``physics_rate_hz / truth_rate_hz`` must be a whole number k); 0 or absent: every physics step;
* ``compression: none | zstd | lz4``: MCAP chunk compression (the MCAP file's own, so rosbags and
  every MCAP reader read it; ``metadata.yaml`` says no rosbag2-level compression).

Errors go through the campaign file's context: ``file:line``, the field, the allowed values.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from hil_campaigns.errors import CampaignError
from hil_common.config import Ctx, allowed
from hil_common.errors import HilError

__all__ = ["COMPRESSIONS", "DATASET_DROPPED", "PROFILES", "RecordSpec"]

PROFILES = ("full", "dataset")
COMPRESSIONS = ("none", "zstd", "lz4")
_KEYS = ("profile", "truth_rate_hz", "compression")
# topic-name endings the dataset profile leaves out: clean twins, the IMU's chip-rate batches, bus frames
DATASET_DROPPED: tuple[str, ...] = ("_clean", "/batch", "/hil/bridge/raw")


@dataclass(frozen=True)
class RecordSpec:
    """What the recording pass writes (see the module doc)."""

    profile: str = "full"
    truth_rate_hz: float = 0.0  # 0: every physics step
    compression: str = "none"

    @property
    def is_default(self) -> bool:
        return self == RecordSpec()

    @property
    def chunk_compression(self) -> str | None:
        """The BagWriter's ``compression`` argument: None, ``zstd`` or ``lz4``."""
        return None if self.compression == "none" else self.compression

    def keeps(self, topic: str) -> bool:
        """Whether the profile records ``topic``."""
        return self.profile == "full" or not any(topic.endswith(end) for end in DATASET_DROPPED)

    def truth_step(self, physics_rate_hz: float) -> int:
        """Record every k-th physics step of ``/hil/truth`` (1: every one)."""
        if not self.truth_rate_hz:
            return 1
        return int(round(physics_rate_hz / self.truth_rate_hz))

    @classmethod
    def from_mapping(cls, value: Any, ctx: Ctx | None = None, physics_rate_hz: float = 1000.0) -> RecordSpec:
        """``record: {profile, truth_rate_hz, compression}``; ``CampaignError`` naming the field (and,
        through ``ctx``, the campaign file's line) for anything else."""
        c = ctx or Ctx({}, "record", CampaignError)

        def fail(key: str | None, msg: str) -> HilError:
            return c.fail(("record",) if key is None else ("record", key), msg)

        if value is None:
            return cls()
        if isinstance(value, str):
            value = {"profile": value}
        if not isinstance(value, Mapping):
            raise fail(None, f"must be a profile name ({allowed(PROFILES)}) or a mapping of {allowed(_KEYS)}")
        for k in value:
            if k not in _KEYS:
                raise fail(str(k), f"unknown key {k!r}; allowed: {allowed(_KEYS)}")
        profile = value.get("profile", "full")
        if profile not in PROFILES:
            raise fail("profile", f"unknown profile {profile!r}; allowed: {allowed(PROFILES)}")
        comp = value.get("compression", "none")
        if comp not in COMPRESSIONS:
            raise fail("compression", f"unknown compression {comp!r}; allowed: {allowed(COMPRESSIONS)}")
        rate = value.get("truth_rate_hz", 0.0)
        if rate is None:
            rate = 0.0
        if isinstance(rate, bool) or not isinstance(rate, int | float) or not math.isfinite(rate) or not (
                0.0 <= rate <= physics_rate_hz):
            raise fail("truth_rate_hz", f"{rate!r} out of range; allowed: 0 (every physics step) or "
                                        f"(0, {physics_rate_hz:g}] Hz dividing physics_rate_hz")
        if rate and profile != "dataset":
            raise fail("truth_rate_hz", f"{rate:g} Hz with profile {profile!r}: only the dataset profile "
                                        "downsamples truth (full records every physics step); allowed: 0")
        if rate:
            k = physics_rate_hz / rate
            if abs(k - round(k)) > 1e-9 * k:
                ks = [physics_rate_hz / n for n in (1, 2, 5, 10, 20, 50)]
                raise fail("truth_rate_hz", f"{rate:g} Hz does not divide physics_rate_hz {physics_rate_hz:g} Hz "
                                            f"into whole steps; allowed: 0 or physics_rate_hz / k, e.g. "
                                            f"{', '.join(f'{x:g}' for x in ks)}")
        return cls(str(profile), float(rate), str(comp))
