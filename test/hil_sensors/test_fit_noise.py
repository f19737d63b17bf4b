"""fit-noise: Burg AR fit (ADAHRS eq. 7), order by information criterion, PSD match, chip-file output,
CSV / rosbag2 / PX4 ULog inputs."""

from __future__ import annotations

import shutil
import struct
from pathlib import Path

import numpy as np
import pytest
from scipy import signal

from hil_sensors.models.config import find_chip_file, load_sensor_config
from hil_sensors.models.stages import ArNoise
from hil_sensors.tools.fit_noise import ar_psd, burg, fit_ar, main

RHO = np.array([0.6, -0.3, 0.2])
SIGMA = 0.5


def _ar_data(n: int = 20_000, seed: int = 0, rho: np.ndarray = RHO) -> np.ndarray:
    w = np.random.default_rng(seed).standard_normal(n) * SIGMA
    return signal.lfilter([1.0], np.concatenate([[1.0], -rho]), w)


def test_burg_recovers_a_known_ar3_and_bic_picks_order_3():
    fit = fit_ar(_ar_data(), max_order=15, criterion="bic")
    assert fit.order == 3
    assert np.allclose(fit.rho, RHO, atol=0.03)
    assert fit.sigma == pytest.approx(SIGMA, rel=0.02)


def test_aic_never_picks_a_lower_order_than_bic():
    x = _ar_data(seed=4)
    assert fit_ar(x, 15, "aic").order >= fit_ar(x, 15, "bic").order


def test_burg_models_are_stable_for_every_order():
    coeffs, power = burg(_ar_data(2000, seed=2), 12)
    assert np.all(np.diff(power) <= 1e-12)
    for rho in coeffs[1:]:
        assert np.all(np.abs(np.roots(np.concatenate([[1.0], -rho]))) < 1.0)


def test_psd_of_the_fitted_ar_model_matches_the_data():
    fs = 100.0
    x = _ar_data(40_000, seed=1)
    fit = fit_ar(x, 15)
    f, p_data = signal.welch(x, fs=fs, nperseg=1024)
    p_model = ar_psd(fit.rho, fit.sigma, fs, f)
    sim = ArNoise(1, np.random.default_rng(9), fit.rho, fit.sigma, fs, highpass_order=0).advance(40_000)[:, 0]
    _, p_sim = signal.welch(sim, fs=fs, nperseg=1024)
    band = f > 0.5
    assert np.mean(np.abs(np.log(p_model[band] / p_data[band]))) < 0.15
    assert np.mean(np.abs(np.log(p_sim[band] / p_data[band]))) < 0.15


def _chip_copy(tmp_path: Path, chip: str) -> Path:
    dst = tmp_path / f"{chip}.yaml"
    shutil.copy(find_chip_file(chip), dst)
    return dst


def test_csv_fit_writes_the_ar_block_into_the_chip_file_and_a_psd_png(tmp_path: Path):
    fs = 1000.0
    n = 8000
    cols = np.stack([_ar_data(n, seed=s) * 1e-2 for s in range(3)], axis=1)
    csv = tmp_path / "static.csv"
    with csv.open("w") as fh:
        fh.write("t,ax,ay,az\n")
        for i in range(n):
            fh.write(f"{i / fs:.6f},{cols[i, 0]:.9g},{cols[i, 1]:.9g},{cols[i, 2]:.9g}\n")
    chip = _chip_copy(tmp_path, "icm20689")
    png = tmp_path / "psd.png"
    rc = main([str(csv), "--columns", "ax", "ay", "az", "--time-column", "t", "--yaml", str(chip),
               "--quantity", "accel", "--unit", "m/s^2", "--png", str(png)])
    assert rc == 0
    text = chip.read_text()
    assert "# TDK InvenSense ICM-20689" in text  # comments preserved
    cfg = load_sensor_config(chip)
    ar = cfg.accel.chain.ar
    assert ar is not None and ar.fit_rate_hz == pytest.approx(fs, rel=1e-6)
    assert np.allclose(np.asarray(ar.coefficients)[:, :3], RHO, atol=0.06)
    assert ar.highpass_order == 4 and ar.highpass_hz == pytest.approx(0.1)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_rosbag2_input(tmp_path: Path):
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    FluidPressure = ts.types["sensor_msgs/msg/FluidPressure"]
    Header = ts.types["std_msgs/msg/Header"]
    Time = ts.types["builtin_interfaces/msg/Time"]
    x = 95_000.0 + _ar_data(3000, seed=3)
    bag = tmp_path / "bag"
    with Writer(bag, version=9) as w:
        conn = w.add_connection("/hil/baro0/pressure", "sensor_msgs/msg/FluidPressure", typestore=ts)
        for i, p in enumerate(x):
            t_ns = i * 10_000_000
            msg = FluidPressure(header=Header(stamp=Time(sec=t_ns // 10**9, nanosec=t_ns % 10**9), frame_id="baro0"),
                                fluid_pressure=float(p), variance=0.0)
            w.write(conn, t_ns, ts.serialize_cdr(msg, "sensor_msgs/msg/FluidPressure"))
    chip = _chip_copy(tmp_path, "ms5611")
    rc = main([str(bag), "--topic", "/hil/baro0/pressure", "--fields", "fluid_pressure", "--yaml", str(chip),
               "--quantity", "pressure", "--unit", "Pa"])
    assert rc == 0
    ar = load_sensor_config(chip).pressure.ar
    assert ar is not None and ar.fit_rate_hz == pytest.approx(100.0, rel=1e-6)
    assert np.allclose(np.asarray(ar.coefficients)[0, :3], RHO, atol=0.08)


def _write_ulog(path: Path, t_us: np.ndarray, xyz: np.ndarray) -> None:
    """A minimal PX4 ULog (header, flag bits, one format, one subscription, data messages)."""
    out = bytearray(b"ULog\x01\x12\x35" + bytes([1]) + struct.pack("<Q", int(t_us[0])))

    def msg(kind: str, payload: bytes) -> None:
        out.extend(struct.pack("<HB", len(payload), ord(kind)))
        out.extend(payload)

    msg("B", bytes(40))
    msg("F", b"sensor_accel:uint64_t timestamp;float x;float y;float z;")
    msg("A", struct.pack("<BH", 0, 1) + b"sensor_accel")
    for t, v in zip(t_us, xyz, strict=True):
        msg("D", struct.pack("<HQfff", 1, int(t), *v))
    path.write_bytes(bytes(out))


def test_px4_ulog_input_takes_the_rate_from_the_timestamps(tmp_path: Path, capsys):
    n = 4000
    xyz = np.stack([_ar_data(n, seed=s) for s in range(3)], axis=1)
    ulg = tmp_path / "static.ulg"
    _write_ulog(ulg, 10**6 + np.arange(n) * 2500, xyz)  # 400 Hz
    chip = _chip_copy(tmp_path, "icm20689")
    rc = main([str(ulg), "--topic", "sensor_accel", "--fields", "x", "y", "z", "--yaml", str(chip),
               "--quantity", "accel", "--unit", "m/s^2", "--max-order", "8"])
    assert rc == 0, capsys.readouterr().err
    ar = load_sensor_config(chip).accel.chain.ar
    assert ar is not None and ar.fit_rate_hz == pytest.approx(400.0, rel=1e-6)


def test_bad_inputs_exit_with_a_message(tmp_path: Path, capsys):
    csv = tmp_path / "a.csv"
    csv.write_text("t,ax\n" + "".join(f"{i},{v}\n" for i, v in enumerate(_ar_data(100))))
    assert main([str(csv), "--columns", "gx", "--rate-hz", "100"]) == 2
    assert "column 'gx' not found" in capsys.readouterr().err
    assert main([str(tmp_path / "missing.csv"), "--columns", "ax"]) == 2
    assert "no such file" in capsys.readouterr().err
    assert main([str(csv), "--columns", "ax"]) == 2
    assert "--rate-hz" in capsys.readouterr().err
