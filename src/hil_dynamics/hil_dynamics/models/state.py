"""TruthBatch: N samples of vehicle ground truth, the input of every sensor model.

A frozen dataclass of arrays with the time axis first; the field names are exactly those of
``hil_msgs/VehicleState`` (NED world, FRD body, SI units, quaternion ``wxyz`` rotating FRD into
NED). Construction checks shapes and coerces dtypes, so a batch that exists is well formed.
Resampling: ``at_times`` is a zero-order hold (the last sample at or before each time),
``interp`` is linear between neighbours with the quaternion by normalised lerp (sign-aligned) and
Euler angles re-derived from it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hil_dynamics.errors import DynamicsError
from hil_dynamics.models.frames import quat_to_euler

__all__ = ["TRUTH_FIELDS", "TruthBatch"]

# field name -> (trailing shape, dtype)
_SPEC: dict[str, tuple[tuple[int, ...], Any]] = {
    "t_ns": ((), np.int64),
    "pos_ned_m": ((3,), np.float64),
    "lat_deg": ((), np.float64),
    "lon_deg": ((), np.float64),
    "alt_m": ((), np.float64),
    "vel_ned_mps": ((3,), np.float64),
    "vel_frd_mps": ((3,), np.float64),
    "quat_wxyz": ((4,), np.float64),
    "euler_rpy_rad": ((3,), np.float64),
    "omega_frd_radps": ((3,), np.float64),
    "alpha_frd_radps2": ((3,), np.float64),
    "accel_ned_mps2": ((3,), np.float64),
    "specific_force_frd_mps2": ((3,), np.float64),
    "gravity_ned_mps2": ((3,), np.float64),
    "wind_ned_mps": ((3,), np.float64),
    "airspeed_frd_mps": ((3,), np.float64),
    "ambient_temp_degc": ((), np.float64),
    "ambient_pressure_pa": ((), np.float64),
    "air_density_kgpm3": ((), np.float64),
    "mag_field_ned_t": ((3,), np.float64),
    "on_ground": ((), np.bool_),
}
TRUTH_FIELDS: tuple[str, ...] = tuple(_SPEC)


@dataclass(frozen=True, eq=False)
class TruthBatch:
    """N truth samples (shapes ``(N,)``, ``(N, 3)``, ``(N, 4)``), ``t_ns`` strictly increasing."""

    t_ns: NDArray[np.int64]
    pos_ned_m: NDArray[np.float64]
    lat_deg: NDArray[np.float64]
    lon_deg: NDArray[np.float64]
    alt_m: NDArray[np.float64]
    vel_ned_mps: NDArray[np.float64]
    vel_frd_mps: NDArray[np.float64]
    quat_wxyz: NDArray[np.float64]
    euler_rpy_rad: NDArray[np.float64]
    omega_frd_radps: NDArray[np.float64]
    alpha_frd_radps2: NDArray[np.float64]
    accel_ned_mps2: NDArray[np.float64]
    specific_force_frd_mps2: NDArray[np.float64]
    gravity_ned_mps2: NDArray[np.float64]
    wind_ned_mps: NDArray[np.float64]
    airspeed_frd_mps: NDArray[np.float64]
    ambient_temp_degc: NDArray[np.float64]
    ambient_pressure_pa: NDArray[np.float64]
    air_density_kgpm3: NDArray[np.float64]
    mag_field_ned_t: NDArray[np.float64]
    on_ground: NDArray[np.bool_]

    FIELDS: ClassVar[tuple[str, ...]] = TRUTH_FIELDS

    def __post_init__(self) -> None:
        n = None
        for name, (trail, dtype) in _SPEC.items():
            raw = getattr(self, name)
            try:
                arr = np.asarray(raw, dtype=dtype)
            except (TypeError, ValueError) as exc:
                raise DynamicsError(
                    f"TruthBatch.{name}: cannot convert to {np.dtype(dtype).name}: {exc}"
                ) from None
            if arr.ndim == len(trail):  # a single sample without the time axis
                arr = arr[np.newaxis, ...]
            if arr.shape[1:] != trail:
                raise DynamicsError(
                    f"TruthBatch.{name}: shape {arr.shape}, expected (N, {', '.join(map(str, trail))})"
                    if trail
                    else f"TruthBatch.{name}: shape {arr.shape}, expected (N,)"
                )
            if n is None:
                n = arr.shape[0]
            elif arr.shape[0] != n:
                raise DynamicsError(f"TruthBatch.{name}: {arr.shape[0]} samples, t_ns has {n}")
            arr.flags.writeable = False
            object.__setattr__(self, name, arr)
        if n and n > 1 and np.any(np.diff(self.t_ns) <= 0):
            raise DynamicsError("TruthBatch.t_ns: must be strictly increasing")

    @classmethod
    def _trusted(cls, **arrays: NDArray[Any]) -> TruthBatch:
        """Fast constructor for producers that already hold arrays of the right dtype and shape.

        Skips the checks of ``__post_init__`` (hil_dynamics.models.sim uses it once per physics step);
        the arrays are still made read-only.
        """
        obj = object.__new__(cls)
        fields = obj.__dict__  # the frozen dataclass's attributes, written as object.__setattr__ would
        for name in TRUTH_FIELDS:
            arr = arrays[name]
            if arr.flags.writeable:
                arr.setflags(write=False)  # (half the cost of assigning flags.writeable)
            fields[name] = arr
        return obj

    # ----------------------------------------------------------------- basic container
    def __len__(self) -> int:
        return int(self.t_ns.shape[0])

    def __repr__(self) -> str:
        if len(self) == 0:
            return "TruthBatch(N=0)"
        return f"TruthBatch(N={len(self)}, t_ns=[{int(self.t_ns[0])} .. {int(self.t_ns[-1])}])"

    def _take(self, index: slice | NDArray[np.intp]) -> TruthBatch:
        return TruthBatch(**{name: getattr(self, name)[index] for name in TRUTH_FIELDS})

    def slice(self, i0: int, i1: int) -> TruthBatch:
        """Samples ``i0 <= i < i1`` (Python slice semantics, negative indices allowed)."""
        return self._take(slice(i0, i1))

    def row(self, i: int) -> TruthBatch:
        """Sample ``i`` as a one-row batch."""
        n = len(self)
        if not -n <= i < n:
            raise DynamicsError(f"TruthBatch.row: index {i} outside [-{n}, {n})")
        i = i % n
        return self._take(slice(i, i + 1))

    @classmethod
    def concat(cls, batches: Sequence[TruthBatch]) -> TruthBatch:
        """Join batches in time order (their ``t_ns`` must keep increasing across the joins)."""
        if len(batches) == 0:
            raise DynamicsError("TruthBatch.concat: batches must hold at least one TruthBatch")
        return cls(**{name: np.concatenate([getattr(b, name) for b in batches]) for name in TRUTH_FIELDS})

    @classmethod
    def empty(cls) -> TruthBatch:
        """A batch with no samples."""
        return cls(**{name: np.zeros((0,) + trail, dtype=dt) for name, (trail, dt) in _SPEC.items()})

    # ----------------------------------------------------------------- resampling
    def _check_times(self, t_ns: ArrayLike, what: str) -> NDArray[np.int64]:
        t = np.atleast_1d(np.asarray(t_ns, dtype=np.int64))
        if len(self) == 0:
            raise DynamicsError(f"TruthBatch.{what}: the batch is empty")
        if t.size and t.min() < self.t_ns[0]:
            raise DynamicsError(
                f"TruthBatch.{what}: t_ns {int(t.min())} before the first sample {int(self.t_ns[0])}"
            )
        return t

    def at_times(self, t_ns: ArrayLike) -> TruthBatch:
        """Zero-order hold: for each time, the last sample at or before it (times may repeat).

        ``t_ns`` ``(M,)``; a time before the first sample raises ``DynamicsError``. The returned
        batch carries the held samples' own fields but the *requested* ``t_ns``; when a time
        repeats, the held batch would not be strictly increasing, so repeated times raise too.
        """
        t = self._check_times(t_ns, "at_times")
        idx = np.searchsorted(self.t_ns, t, side="right") - 1
        out = {name: getattr(self, name)[idx] for name in TRUTH_FIELDS}
        out["t_ns"] = t
        return TruthBatch(**out)

    def interp(self, t_ns: ArrayLike) -> TruthBatch:
        """Linear interpolation at ``t_ns`` ``(M,)`` inside ``[t_ns[0], t_ns[-1]]`` (else raises).

        Quaternions by normalised lerp (the second made to share the first's hemisphere), Euler
        angles re-derived from them, longitude across +-180 deg unwrapped, ``on_ground`` held
        (zero-order) from the earlier neighbour.
        """
        t = self._check_times(t_ns, "interp")
        if t.size and t.max() > self.t_ns[-1]:
            raise DynamicsError(
                f"TruthBatch.interp: t_ns {int(t.max())} after the last sample {int(self.t_ns[-1])}"
            )
        n = len(self)
        i1 = np.clip(np.searchsorted(self.t_ns, t, side="right"), 1, max(n - 1, 1))
        i0 = i1 - 1
        if n == 1:
            i0 = i1 = np.zeros_like(t, dtype=np.intp)
            w = np.zeros(t.shape)
        else:
            t0 = self.t_ns[i0]
            dt = (self.t_ns[i1] - t0).astype(np.float64)
            w = np.clip((t - t0).astype(np.float64) / dt, 0.0, 1.0)
        out: dict[str, Any] = {"t_ns": t}
        for name in TRUTH_FIELDS:
            if name in ("t_ns", "euler_rpy_rad", "on_ground", "quat_wxyz", "lon_deg"):
                continue
            a = getattr(self, name)
            wa = w.reshape((-1,) + (1,) * (a.ndim - 1))
            out[name] = a[i0] + wa * (a[i1] - a[i0])
        lon0, lon1 = self.lon_deg[i0], self.lon_deg[i1]
        dlon = (lon1 - lon0 + 180.0) % 360.0 - 180.0
        out["lon_deg"] = (lon0 + w * dlon + 180.0) % 360.0 - 180.0
        q0, q1 = self.quat_wxyz[i0], self.quat_wxyz[i1]
        sign = np.where(np.sum(q0 * q1, axis=1, keepdims=True) < 0.0, -1.0, 1.0)
        q = q0 + w[:, None] * (sign * q1 - q0)
        q /= np.linalg.norm(q, axis=1, keepdims=True)
        out["quat_wxyz"] = q
        out["euler_rpy_rad"] = quat_to_euler(q)
        out["on_ground"] = np.where(w >= 1.0, self.on_ground[i1], self.on_ground[i0])
        return TruthBatch(**out)

    # ----------------------------------------------------------------- serialisation
    def to_dict(self) -> dict[str, NDArray[Any]]:
        """Field name -> a writable copy of its array."""
        return {name: np.array(getattr(self, name)) for name in TRUTH_FIELDS}

    @classmethod
    def from_dict(cls, data: Mapping[str, ArrayLike]) -> TruthBatch:
        """Inverse of ``to_dict`` (array-likes accepted); missing or unknown keys raise."""
        missing = [k for k in TRUTH_FIELDS if k not in data]
        unknown = [k for k in data if k not in _SPEC]
        if missing or unknown:
            raise DynamicsError(
                f"TruthBatch.from_dict: missing keys {missing}, unknown keys {unknown}; "
                f"allowed keys are {list(TRUTH_FIELDS)}"
            )
        return cls(**{k: np.asarray(data[k]) for k in TRUTH_FIELDS})


# keep the dataclass field order and the contract's order in lock step
assert tuple(f.name for f in fields(TruthBatch)) == TRUTH_FIELDS
