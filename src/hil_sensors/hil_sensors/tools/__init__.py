"""Command-line tools of hil_sensors: ``fit_noise`` (AR background noise from a static log)."""

__all__ = ["fit_noise"]
