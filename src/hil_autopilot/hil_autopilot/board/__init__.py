"""Board support of the reference autopilot: its sensors read through PX4-style drivers over buses
(the chip path), its motor outputs as PWM widths. See :mod:`hil_autopilot.board.board`."""

from hil_autopilot.board.board import (
    BOARD_EVENT_KINDS,
    Board,
    I2cDevice,
    SensorTimeouts,
    SpiDevice,
    pwm_us,
)

__all__ = ["BOARD_EVENT_KINDS", "Board", "I2cDevice", "SensorTimeouts", "SpiDevice", "pwm_us"]
