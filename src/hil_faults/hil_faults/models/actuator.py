"""Actuator faults: the per-rotor effectiveness factors of the ``actuator`` layer's ``loe`` faults.

:func:`rotor_effectiveness` is what the closed loop hands the dynamics for one control period:
one factor per actuator of the airframe, 1 where no fault acts, else the product of the active
``loe`` faults' values (``neutral + (magnitude - neutral) * envelope``, neutral 1: the fault's
window, intermittency and ramp/sine profile as for every other mode). The rotor model multiplies
the rotor's thrust and drag torque by it. Pure: numpy only.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np
from numpy.typing import NDArray

from hil_faults.errors import FaultError
from hil_faults.models import catalog
from hil_faults.models.fault import FaultCase

__all__ = ["actuator_faults", "rotor_effectiveness"]


def actuator_faults(faults: Iterable[FaultCase], n_act: int) -> tuple[FaultCase, ...]:
    """The ``actuator``-layer faults of ``faults``; a ``motor<i>`` beyond the airframe's ``n_act``
    actuators raises ``FaultError`` naming the fault's target."""
    out = []
    for f in faults:
        if f.layer != "actuator":
            continue
        i = catalog.actuator_index(f.target)
        if i is None or i >= n_act:
            raise FaultError(f"fault {f.fault_id!r} field 'target': {f.target!r} is not an actuator of the "
                             f"airframe; allowed: motors, motor0..motor{n_act - 1}", field="target")
        out.append(f)
    return tuple(out)


def rotor_effectiveness(faults: Sequence[FaultCase], n_act: int, t_ns: int) -> NDArray[np.float64]:
    """``(n_act,)`` effectiveness factors at sim time ``t_ns`` of the ``actuator_faults``."""
    eff = np.ones(n_act)
    for f in faults:
        value = max(0.0, 1.0 + (f.magnitude - 1.0) * f.envelope_at(int(t_ns)))  # a sine never goes negative
        i = catalog.actuator_index(f.target)
        if i is None or i < 0:
            eff *= value
        else:
            eff[i] *= value
    return eff
