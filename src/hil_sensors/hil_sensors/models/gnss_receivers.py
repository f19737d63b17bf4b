"""The GNSS receiver of a chip file's ``fidelity``: ``simple`` (hil_sensors.models.gnss) or
``constellation`` (hil_sensors.models.gnss_constellation). It sits above both, so neither imports the
other."""

from __future__ import annotations

from collections.abc import Sequence

from hil_faults.models.fault import FaultCase
from hil_sensors.errors import SensorError
from hil_sensors.models.config import GnssConfig
from hil_sensors.models.gnss import GnssReceiver, SimpleGnssReceiver
from hil_sensors.models.gnss_constellation.adapter import make_receiver

__all__ = ["make_gnss_receiver"]


def make_gnss_receiver(cfg: GnssConfig, instance: str = "gnss0", faults: Sequence[FaultCase] = (),
                       start_epoch_utc: str | None = None) -> GnssReceiver:
    """The receiver of the chip file's ``fidelity`` (``simple`` | ``constellation``).

    ``start_epoch_utc`` (ISO-8601 UTC of sim time 0, the campaign's ``start_epoch``) places the
    constellation in the sky; the simple fidelity has no sky and ignores it. Empty/None keeps the
    chip file's ``constellation.start_epoch``.
    """
    if cfg.fidelity == "simple":
        return SimpleGnssReceiver(cfg, instance, faults)
    if cfg.fidelity == "constellation":
        rx = make_receiver(cfg, instance, faults)
        if start_epoch_utc:
            rx.set_start_epoch(start_epoch_utc)
        return rx
    raise SensorError(f"{cfg.path}: field 'fidelity': unknown value {cfg.fidelity!r}; "
                      "allowed: simple, constellation", field="fidelity")
