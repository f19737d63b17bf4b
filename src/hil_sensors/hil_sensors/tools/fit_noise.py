"""fit-noise: AR background-noise model (ADAHRS eq. 7) fitted by Burg's method from a static log.

    hil fit-noise LOG --yaml config/sensors/icm20689.yaml --quantity accel --unit m/s^2 \\
        [--columns ax ay az | --topic /hil/imu0/imu --fields linear_acceleration.x ...] \\
        [--rate-hz 1000] [--max-order 20] [--criterion bic] [--png psd.png]

Inputs (chosen by the file name): a CSV file (``--columns`` names or 0-based indexes, optional
``--time-column`` in seconds to derive the rate), a rosbag2 directory or ``.mcap``/``.db3`` file
(read with rosbags; ``--topic`` and ``--fields`` paths such as ``linear_acceleration.x``), or a
PX4 ULog ``.ulg`` (read with pyulog; ``--topic`` e.g. ``sensor_accel``, ``--fields`` e.g. ``x y z``,
rate from the log's timestamps). One column per sensor axis.

Per axis the mean is removed (the chain's AR noise is zero-mean; ``--keep-mean`` stores
``c = mean (1 - sum rho)`` instead), Burg's recursion gives every order up to ``--max-order``, and the
order minimising the information criterion (AIC ``N ln E_p + 2p`` or BIC ``N ln E_p + p ln N``,
``E_p`` the order-p prediction error power) is kept. The axes' coefficient lists are padded with
zeros to one length. With ``--yaml`` the ``<quantity>.ar`` block of the chip file is written
(comments and the rest of the file preserved, every number with unit and source), including the
high-pass filter of ADAHRS Table 2. ``--png`` plots the measured PSD (Welch) against the fitted
model's (ADAHRS Fig. 5): the analytic AR PSD and the PSD of noise simulated by the chain's own
:class:`~hil_sensors.models.stages.ArNoise` (with the high-pass filter).
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import signal

from hil_sensors.errors import SensorError

__all__ = ["ArFit", "burg", "fit_ar", "load_log", "main", "select_order", "write_yaml"]

FloatArray = NDArray[np.float64]
CRITERIA = ("aic", "bic")


@dataclass(frozen=True)
class ArFit:
    """One axis: ``X_t = c + sum rho_i X_{t-i} + eps``, ``eps ~ N(0, sigma^2)``."""

    rho: FloatArray  # (p,)
    sigma: float
    constant: float
    order: int
    criterion: str
    criterion_values: FloatArray  # (max_order + 1,) for orders 0..max_order
    n_samples: int


def burg(x: FloatArray, max_order: int) -> tuple[list[FloatArray], FloatArray]:
    """Burg's method: AR coefficients ``rho`` (``X_t = sum rho_i X_{t-i} + e``) for orders 0..max_order.

    Returns ``(coefficients per order, prediction error power E_p (max_order + 1,))``. The
    reflection coefficient of each stage minimises the sum of forward and backward errors, so every
    model is stable (``|k| < 1``).
    """
    x = np.asarray(x, dtype=float)
    n = x.shape[0]
    if max_order < 1 or max_order >= n - 1:
        raise SensorError(f"max_order: must be in [1, {n - 2}] for {n} samples, got {max_order}")
    f = x[1:].copy()  # forward errors
    b = x[:-1].copy()  # backward errors
    a = np.array([1.0])  # prediction-error filter 1 + a_1 z^-1 + ...
    power = np.empty(max_order + 1)
    power[0] = float(np.dot(x, x) / n)
    coeffs: list[FloatArray] = [np.zeros(0)]
    for p in range(1, max_order + 1):
        den = float(np.dot(f, f) + np.dot(b, b))
        k = -2.0 * float(np.dot(f, b)) / den if den > 0 else 0.0
        a_ext = np.concatenate([a, [0.0]])
        a = a_ext + k * a_ext[::-1]
        power[p] = power[p - 1] * (1.0 - k * k)
        coeffs.append(-a[1:].copy())
        f, b = f[1:] + k * b[1:], b[:-1] + k * f[:-1]
    return coeffs, power


def select_order(power: FloatArray, n: int, criterion: str = "bic") -> tuple[int, FloatArray]:
    """Order minimising AIC or BIC from the error powers of orders 0..P; returns (order, values)."""
    if criterion not in CRITERIA:
        raise SensorError(f"criterion: unknown {criterion!r}; allowed values: {list(CRITERIA)}")
    p = np.arange(power.shape[0])
    penalty = 2.0 * p if criterion == "aic" else p * math.log(n)
    values = n * np.log(np.maximum(power, 1e-300)) + penalty
    return int(np.argmin(values)), values


def fit_ar(x: FloatArray, max_order: int = 20, criterion: str = "bic", keep_mean: bool = False) -> ArFit:
    """Fit one axis (see the module docstring)."""
    x = np.asarray(x, dtype=float)
    if x.ndim != 1 or x.shape[0] < 10 or not np.all(np.isfinite(x)):
        raise SensorError("data: need at least 10 finite samples per axis")
    mean = float(x.mean())
    coeffs, power = burg(x - mean, max_order)
    order, values = select_order(power, x.shape[0], criterion)
    rho = coeffs[order]
    c = mean * (1.0 - float(rho.sum())) if keep_mean else 0.0
    return ArFit(rho, math.sqrt(float(power[order])), c, order, criterion, values, int(x.shape[0]))


def ar_psd(rho: FloatArray, sigma: float, fs_hz: float, f_hz: FloatArray) -> FloatArray:
    """One-sided PSD of the AR process: ``2 sigma^2 / fs / |1 - sum rho_i e^(-j w i)|^2``."""
    _, h = signal.freqz([1.0], np.concatenate([[1.0], -np.asarray(rho)]), worN=f_hz, fs=fs_hz)
    return 2.0 * sigma * sigma / fs_hz * np.abs(h) ** 2


# ---------------------------------------------------------------------------------- readers
def _read_csv(path: Path, columns: Sequence[str], time_column: str | None) -> tuple[FloatArray, FloatArray | None]:
    with path.open(newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    if not rows:
        raise SensorError(f"{path}: empty CSV file")
    header = rows[0]
    has_header = any(not _is_number(h) for h in header)
    body = rows[1:] if has_header else rows

    def index(col: str) -> int:
        if col.isdigit():
            return int(col)
        if has_header and col in header:
            return header.index(col)
        raise SensorError(f"{path}: column {col!r} not found; columns: {header if has_header else list(range(len(header)))}")

    if not columns:
        raise SensorError("--columns: name the CSV columns to fit (one per axis)")
    try:
        data = np.array([[float(r[index(c)]) for c in columns] for r in body if r])
        t = np.array([float(r[index(time_column)]) for r in body if r]) if time_column else None
    except (ValueError, IndexError) as exc:
        raise SensorError(f"{path}: cannot read numbers from the CSV rows: {exc}") from None
    return data, t


def _is_number(s: str) -> bool:
    try:
        float(s)
        return True
    except ValueError:
        return False


def _field(msg: Any, path: str) -> float:
    obj = msg
    for part in path.split("."):
        if not hasattr(obj, part):
            raise SensorError(f"--fields: message has no field {path!r} ({part!r} missing)")
        obj = getattr(obj, part)
    return float(obj)


def _read_rosbag(path: Path, topic: str | None, fields: Sequence[str]) -> tuple[FloatArray, FloatArray]:
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    if not topic or not fields:
        raise SensorError("rosbag2: give --topic and --fields (e.g. linear_acceleration.x linear_acceleration.y ...)")
    bag = path if path.is_dir() else path
    rows: list[list[float]] = []
    times: list[float] = []
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        if not conns:
            raise SensorError(f"{path}: no topic {topic!r}; topics: {sorted({c.topic for c in reader.connections})}")
        for conn, t_ns, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            stamp = getattr(getattr(msg, "header", None), "stamp", None)
            times.append(stamp.sec + stamp.nanosec * 1e-9 if stamp is not None else t_ns * 1e-9)
            rows.append([_field(msg, f) for f in fields])
    return np.array(rows), np.array(times)


def _read_ulog(path: Path, topic: str | None, fields: Sequence[str]) -> tuple[FloatArray, FloatArray]:
    from pyulog import ULog

    if not topic or not fields:
        raise SensorError("ULog: give --topic (e.g. sensor_accel) and --fields (e.g. x y z)")
    try:
        log = ULog(str(path), [topic])
    except Exception as exc:  # noqa: BLE001 - pyulog raises plain exceptions on bad files
        raise SensorError(f"{path}: cannot read the ULog: {exc}") from None
    if not log.data_list:
        raise SensorError(f"{path}: no topic {topic!r} in the log")
    d = log.data_list[0].data
    missing = [f for f in fields if f not in d]
    if missing:
        raise SensorError(f"{path}: topic {topic!r} has no field {missing[0]!r}; fields: {sorted(d)}")
    return np.stack([np.asarray(d[f], dtype=float) for f in fields], axis=1), np.asarray(d["timestamp"]) * 1e-6


def load_log(path: str | Path, columns: Sequence[str] = (), time_column: str | None = None,
             topic: str | None = None, fields: Sequence[str] = ()) -> tuple[FloatArray, FloatArray | None]:
    """``(data (N, k), times_s (N,) or None)`` from a CSV, a rosbag2 or a PX4 ULog."""
    p = Path(path)
    if not p.exists():
        raise SensorError(f"{p}: no such file or directory")
    if p.suffix == ".csv":
        return _read_csv(p, columns, time_column)
    if p.suffix == ".ulg":
        return _read_ulog(p, topic, fields)
    if p.is_dir() or p.suffix in (".mcap", ".db3"):
        return _read_rosbag(p, topic, fields)
    raise SensorError(f"{p}: unknown log type; allowed: .csv, .ulg, a rosbag2 directory, .mcap, .db3")


def _rate_from_times(t: FloatArray) -> float:
    dt = np.diff(t)
    if dt.size == 0 or np.any(dt <= 0):
        raise SensorError("timestamps: must increase; give --rate-hz instead")
    rate = 1.0 / float(np.median(dt))
    if np.max(np.abs(dt - 1.0 / rate)) > 0.1 / rate:
        print(f"warning: irregular sampling (median rate {rate:.4g} Hz); the AR fit assumes a uniform grid",
              file=sys.stderr)
    return rate


# ---------------------------------------------------------------------------------- output
def write_yaml(path: str | Path, quantity: str, fits: Sequence[ArFit], fs_hz: float, unit: str, source: str,
               highpass: tuple[int, float, float] = (4, 0.1, 1.0)) -> None:
    """Write the ``<quantity>.ar`` block into a chip file, keeping comments and the rest of the file.

    The file is re-read with the chip loader afterwards; a file the loader refuses is not left behind.
    """
    from ruamel.yaml import YAML
    from ruamel.yaml.comments import CommentedMap

    from hil_sensors.models.config import load_sensor_config

    p = Path(path)
    yaml = YAML()
    yaml.preserve_quotes = True
    yaml.width = 4096
    try:
        doc = yaml.load(p.read_text(encoding="utf-8"))
    except OSError as exc:
        raise SensorError(f"{p}: cannot read the chip file: {exc.strerror}") from None
    if quantity not in doc:
        raise SensorError(f"{p}: no '{quantity}' block; quantities in this file: "
                          f"{[k for k in doc if k in ('accel', 'gyro', 'mag', 'pressure')]}")
    order = max(f.order for f in fits)
    coeffs = [[float(v) for v in np.pad(f.rho, (0, order - f.order))] for f in fits]
    if order == 0:
        raise SensorError("the information criterion chose order 0 (white noise) on every axis: "
                          "model it as noise_density instead of an AR block")

    def num(value: Any, u: str) -> CommentedMap:
        m = CommentedMap()
        m["value"] = value
        m["unit"] = u
        m["source"] = source
        m.fa.set_flow_style()
        return m

    ar = CommentedMap()
    ar["coefficients"] = num(coeffs if len(coeffs) > 1 else coeffs[0], "1")
    ar["sigma"] = num([float(f.sigma) for f in fits] if len(fits) > 1 else float(fits[0].sigma), unit)
    ar["constant"] = num([float(f.constant) for f in fits] if len(fits) > 1 else float(fits[0].constant), unit)
    ar["fit_rate"] = num(float(fs_hz), "Hz")
    hp_src = "ADAHRS paper Table 2 (4th-order Chebyshev I high-pass, 0.1 Hz, 1 dB)"
    for key, value, u in (("highpass_order", highpass[0], "1"), ("highpass_passband", highpass[1], "Hz"),
                          ("highpass_ripple", highpass[2], "dB")):
        ar[key] = num(value, u)
        ar[key]["source"] = hp_src
    doc[quantity]["ar"] = ar
    backup = p.read_text(encoding="utf-8")
    with p.open("w", encoding="utf-8") as fh:
        yaml.dump(doc, fh)
    try:
        load_sensor_config(p)
    except SensorError:
        p.write_text(backup, encoding="utf-8")
        raise


def plot_psd(path: str | Path, data: FloatArray, fits: Sequence[ArFit], fs_hz: float, labels: Sequence[str],
             highpass: tuple[int, float, float], seed: int = 0) -> None:
    """Measured (Welch) vs fitted PSD per axis, ADAHRS Fig. 5 style, to a PNG (Agg backend)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from hil_sensors.models.stages import ArNoise

    k = data.shape[1]
    fig, axes = plt.subplots(k, 1, figsize=(8, 3 * k), squeeze=False)
    n = data.shape[0]
    nper = int(min(n, max(256, 2 ** int(math.log2(max(n // 8, 256))))))
    for i in range(k):
        ax = axes[i, 0]
        f, p_meas = signal.welch(data[:, i] - data[:, i].mean(), fs=fs_hz, nperseg=nper)
        ax.loglog(f[1:], p_meas[1:], label="measured", lw=1.0)
        ax.loglog(f[1:], ar_psd(fits[i].rho, fits[i].sigma, fs_hz, f[1:]), label=f"AR({fits[i].order}) model", lw=1.2)
        if fits[i].order > 0:
            sim = ArNoise(1, np.random.default_rng(seed + i), fits[i].rho, fits[i].sigma, fs_hz, 0.0,
                          highpass[0], highpass[1], highpass[2]).advance(n)[:, 0]
            _, p_sim = signal.welch(sim, fs=fs_hz, nperseg=nper)
            ax.loglog(f[1:], p_sim[1:], label="simulated (AR + high-pass)", lw=0.8, alpha=0.8)
        ax.set_title(f"{labels[i]}: {fits[i].criterion.upper()} order {fits[i].order}")
        ax.set_xlabel("frequency [Hz]")
        ax.set_ylabel("PSD [unit^2/Hz]")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(str(path), dpi=100)
    plt.close(fig)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="hil fit-noise", description=__doc__.split("\n\n")[0])
    ap.add_argument("log", help="static log: .csv, .ulg, a rosbag2 directory, .mcap or .db3")
    ap.add_argument("--columns", nargs="*", default=[], help="CSV columns (names or 0-based indexes), one per axis")
    ap.add_argument("--time-column", default=None, help="CSV column of the sample time [s]")
    ap.add_argument("--topic", default=None, help="rosbag2 topic or ULog topic name")
    ap.add_argument("--fields", nargs="*", default=[], help="message field paths, one per axis")
    ap.add_argument("--rate-hz", type=float, default=None, help="sample rate [Hz] (else from the timestamps)")
    ap.add_argument("--max-order", type=int, default=20, help="highest AR order tried (default 20)")
    ap.add_argument("--criterion", choices=CRITERIA, default="bic", help="information criterion (default bic)")
    ap.add_argument("--keep-mean", action="store_true", help="store the mean as the AR constant c")
    ap.add_argument("--yaml", default=None, help="chip file to write the <quantity>.ar block into")
    ap.add_argument("--quantity", default=None, choices=("accel", "gyro", "mag", "pressure"),
                    help="quantity block of the chip file")
    ap.add_argument("--unit", default=None, help="unit of the logged values as the chip file spells it (e.g. m/s^2, deg/s)")
    ap.add_argument("--png", default=None, help="write measured vs simulated PSD to this PNG")
    args = ap.parse_args(argv)
    try:
        data, times = load_log(args.log, args.columns, args.time_column, args.topic, args.fields)
        if data.ndim != 2 or data.shape[0] < 10:
            raise SensorError(f"{args.log}: need at least 10 samples, got {data.shape[0]}")
        fs = args.rate_hz if args.rate_hz else (_rate_from_times(times) if times is not None else None)
        if not fs or fs <= 0:
            raise SensorError("--rate-hz: give the sample rate (the log has no usable timestamps)")
        fits = [fit_ar(data[:, i], args.max_order, args.criterion, args.keep_mean) for i in range(data.shape[1])]
        names = list(args.columns or args.fields or [f"axis{i}" for i in range(data.shape[1])])
        for name, fit in zip(names, fits, strict=True):
            print(f"{name}: AR({fit.order}) by {fit.criterion.upper()}, sigma {fit.sigma:.6g}, "
                  f"rho {np.array2string(fit.rho, precision=5)}")
        hp = (4, 0.1, 1.0)
        if args.yaml:
            if not args.quantity or not args.unit:
                raise SensorError("--yaml needs --quantity and --unit")
            src = (f"fit-noise: Burg AR fit, order by {args.criterion.upper()}, from {Path(args.log).name} "
                   f"({data.shape[0]} samples at {fs:g} Hz)")
            write_yaml(args.yaml, args.quantity, fits, fs, args.unit, src, hp)
            print(f"wrote {args.quantity}.ar to {args.yaml}")
        if args.png:
            plot_psd(args.png, data, fits, fs, names, hp)
            print(f"wrote {args.png}")
    except SensorError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
