"""Chip files: the four shipped chips load; bad files name the file, the key and the allowed values."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from hil_sensors.errors import SensorError
from hil_sensors.models.config import (
    BaroConfig,
    GnssConfig,
    ImuConfig,
    MagConfig,
    find_chip_file,
    ideal_config,
    load_chip,
    load_sensor_config,
    parse_sensor_config,
)

CHIPS = {"icm20689": ImuConfig, "ist8310": MagConfig, "ms5611": BaroConfig, "ublox_m8n": GnssConfig}


@pytest.mark.parametrize("chip", sorted(CHIPS))
def test_each_shipped_chip_file_loads_into_its_config_type(chip):
    cfg = load_chip(chip)
    assert isinstance(cfg, CHIPS[chip])
    assert cfg.chip == chip
    assert cfg.rate_hz > 0
    assert all(src.strip() for src in cfg.sources.values())


@pytest.mark.parametrize("chip", sorted(CHIPS))
def test_every_number_in_the_shipped_files_has_a_unit_and_a_source(chip):
    data = yaml.safe_load(find_chip_file(chip).read_text())

    def walk(node, key=""):
        if isinstance(node, dict) and "value" in node:
            assert node.get("unit") not in (None, ""), key
            assert node.get("source") not in (None, ""), key
        elif isinstance(node, dict):
            for k, v in node.items():
                walk(v, f"{key}.{k}")
        elif isinstance(node, (int, float)) and not isinstance(node, bool):
            raise AssertionError(f"bare number at {key}")

    walk(data)


def test_datasheet_units_are_converted_to_si():
    cfg = load_chip("icm20689")
    assert cfg.accel.chain.lsb[0] == pytest.approx(9.80665 / 2048)
    assert cfg.gyro.chain.lsb[0] == pytest.approx(math.radians(2000 / 32768))
    assert cfg.gyro.chain.noise_density[0] == pytest.approx(math.radians(0.008))
    assert cfg.accel.chain.noise_density[0] == pytest.approx(100e-6 * 9.80665)
    assert cfg.accel.chain.scale_temp_coeff_per_k[0] == pytest.approx(0.00026)
    mag = load_chip("ist8310")
    assert mag.mag.lsb[0] == pytest.approx(1e-4 / 1320, rel=1e-6)
    assert mag.mag.full_scale_high == pytest.approx((1.6e-3, 1.6e-3, 2.5e-3))
    baro = load_chip("ms5611")
    assert baro.pressure.full_scale_low[0] == pytest.approx(1000.0)
    assert baro.pressure.lsb[0] == pytest.approx(1.0)


def _imu_text(extra: str) -> dict:
    base = {
        "chip": "x", "kind": "imu",
        "rate": {"value": 100, "unit": "Hz", "source": "test"},
        "accel": {"odr": {"value": 200, "unit": "Hz", "source": "test"}},
        "gyro": {"odr": {"value": 200, "unit": "Hz", "source": "test"}},
    }
    base.update(yaml.safe_load(extra) or {})
    return base


def test_a_minimal_file_is_an_ideal_sensor():
    cfg = parse_sensor_config(_imu_text(""), "mini.yaml")
    c = cfg.gyro.chain
    assert c.noise_density == (0.0, 0.0, 0.0)
    assert c.scale_factor == (1.0, 1.0, 1.0)
    assert c.dynamics.model == "static"
    assert math.isinf(c.full_scale_high[0])


def test_unknown_key_names_file_key_and_allowed_keys():
    data = _imu_text("")
    data["gyro"]["noise_densty"] = {"value": 1, "unit": "rad/s/sqrt(Hz)", "source": "x"}
    with pytest.raises(SensorError, match=r"^bad\.yaml: field 'gyro\.noise_densty': unknown key 'noise_densty'; allowed: .*noise_density"):
        parse_sensor_config(data, "bad.yaml")


def test_wrong_unit_lists_the_allowed_units():
    data = _imu_text("")
    data["gyro"]["noise_density"] = {"value": 1, "unit": "rad/s", "source": "x"}
    with pytest.raises(SensorError, match=r"field 'gyro\.noise_density\.unit': unit 'rad/s' not allowed; allowed: .*deg/s/sqrt\(Hz\)"):
        parse_sensor_config(data, "bad.yaml")


def test_a_number_without_source_is_refused():
    data = _imu_text("")
    data["gyro"]["bias_fixed"] = {"value": 1, "unit": "rad/s"}
    with pytest.raises(SensorError, match=r"field 'gyro\.bias_fixed\.source': required"):
        parse_sensor_config(data, "bad.yaml")


def test_a_bare_number_is_refused():
    data = _imu_text("")
    data["gyro"]["bias_fixed"] = 0.1
    with pytest.raises(SensorError, match=r"field 'gyro\.bias_fixed': expected \{value"):
        parse_sensor_config(data, "bad.yaml")


def test_unknown_kind_and_dynamics_model_list_the_allowed_values():
    with pytest.raises(SensorError, match=r"field 'kind': unknown value 'lidar'; allowed: imu, mag, baro, gnss$"):
        parse_sensor_config({"chip": "x", "kind": "lidar"}, "bad.yaml")
    data = _imu_text("")
    data["gyro"]["dynamics"] = {"model": "third_order"}
    with pytest.raises(SensorError, match=r"gyro\.dynamics\.model': unknown value 'third_order'; allowed: static, second_order, hysteretic$"):
        parse_sensor_config(data, "bad.yaml")


def test_wrong_shape_and_out_of_range_values_are_refused():
    data = _imu_text("")
    data["gyro"]["bias_fixed"] = {"value": [1, 2], "unit": "rad/s", "source": "x"}
    with pytest.raises(SensorError, match=r"gyro\.bias_fixed\.value': expected shape \(3,\)"):
        parse_sensor_config(data, "bad.yaml")
    data = _imu_text("")
    data["gyro"]["noise_density"] = {"value": -1, "unit": "rad/s/sqrt(Hz)", "source": "x"}
    with pytest.raises(SensorError, match=r"gyro\.noise_density\.value': must be >= 0"):
        parse_sensor_config(data, "bad.yaml")


def test_publish_rate_above_the_chip_rate_is_refused():
    data = _imu_text("")
    data["rate"]["value"] = 500
    with pytest.raises(SensorError, match="must not exceed the chip ODR"):
        parse_sensor_config(data, "bad.yaml")


def test_a_user_adds_a_chip_by_adding_a_file(tmp_path: Path, monkeypatch):
    text = find_chip_file("ms5611").read_text().replace("chip: ms5611", "chip: my_baro")
    (tmp_path / "my_baro.yaml").write_text(text)
    monkeypatch.setenv("HIL_SENSOR_CONFIG_PATH", str(tmp_path))
    cfg = load_chip("my_baro")
    assert isinstance(cfg, BaroConfig) and cfg.chip == "my_baro"
    with pytest.raises(SensorError, match="known chips: .*icm20689"):
        load_chip("no_such_chip")


def test_unreadable_and_invalid_yaml_name_the_file(tmp_path: Path):
    with pytest.raises(SensorError, match="cannot read"):
        load_sensor_config(tmp_path / "missing.yaml")
    bad = tmp_path / "broken.yaml"
    bad.write_text("chip: [unclosed\n")
    with pytest.raises(SensorError, match=r"broken\.yaml:2: not valid YAML"):
        load_sensor_config(bad)


def test_ideal_config_removes_every_error():
    cfg = ideal_config(load_chip("icm20689"))
    c = cfg.accel.chain
    assert c.noise_density == (0.0, 0.0, 0.0) and c.lsb == (0.0, 0.0, 0.0) and c.dynamics.model == "static"
    g = ideal_config(load_chip("ublox_m8n"))
    assert g.latency_s == 0.0 and np.all(np.asarray(g.position_gm_sigma_m) == 0.0)


def test_errors_in_a_chip_file_name_its_line(tmp_path: Path):
    text = find_chip_file("icm20689").read_text()
    lines = text.splitlines()
    i = next(n for n, line in enumerate(lines) if line.strip().startswith("noise_density:"))
    lines[i] = lines[i].replace("noise_density:", "noise_densty:", 1)
    bad = tmp_path / "icm.yaml"
    bad.write_text("\n".join(lines) + "\n")
    with pytest.raises(SensorError, match=rf"icm\.yaml:{i + 1}: field '\w+\.noise_densty': unknown key") as exc:
        load_sensor_config(bad)
    assert exc.value.field.endswith(".noise_densty")
    assert "\nrate:\n  value: 1000\n" in text
    bad.write_text(text.replace("\nrate:\n  value: 1000\n", "\nrate:\n  value: -5\n"))
    line = text.splitlines().index("rate:") + 2
    with pytest.raises(SensorError, match=rf"icm\.yaml:{line}: field 'rate\.value': must be > 0 Hz"):
        load_sensor_config(bad)


def test_a_gnss_chip_names_its_fidelity_and_the_allowed_ones():
    from dataclasses import replace

    from hil_sensors.models.gnss_receivers import make_gnss_receiver

    cfg = load_chip("ublox_m8n")
    with pytest.raises(SensorError, match=r"ublox_m8n\.yaml: field 'fidelity': unknown value 'exact'; "
                       r"allowed: simple, constellation$"):
        parse_sensor_config({**yaml.safe_load(Path(cfg.path).read_text()), "fidelity": "exact"}, cfg.path)
    with pytest.raises(SensorError, match=r"field 'fidelity': unknown value 'exact'; allowed: simple, constellation"):
        make_gnss_receiver(replace(cfg, fidelity="exact"))
