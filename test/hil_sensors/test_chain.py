"""The measurement chain's compiled pass: the numbers of its stages composed one after another."""

from __future__ import annotations

import numpy as np
import pytest

from hil_sensors.errors import SensorError
from hil_sensors.models.chain import MeasurementChain
from hil_sensors.models.config import load_chip
from hil_sensors.models.stages import interp_sorted, output_stages

FS_HZ = 8000.0
DT_NS = 125_000


def _gyro_chain(seed: int = 5) -> MeasurementChain:
    return MeasurementChain(load_chip("icm20689").gyro.chain, FS_HZ, np.random.default_rng(seed))


def _inputs(n: int):
    rng = np.random.default_rng(1)
    t = np.arange(1, n + 1, dtype=np.int64) * DT_NS
    x = np.cumsum(rng.standard_normal((n, 3)), axis=0) * 0.01
    temp = 20.0 + np.cumsum(rng.standard_normal(n)) * 0.01
    return t, x, temp


def test_the_compiled_pass_gives_the_numbers_of_the_stages_one_after_another():
    t, x, temp = _inputs(3000)
    out = _gyro_chain().run(x, t, temp)
    twin = _gyro_chain()  # same seed: the same stages with the same streams, run by hand
    y = twin._dynamics.apply(x)
    yc = twin._scale.apply(y, temp)
    bc = twin._bias.random_part(len(t)) + twin._bias.temperature_part(temp)
    nz = twin._noise.draw(len(t))
    expected = output_stages(yc + bc + nz, twin._dead, twin._sat, twin._quant)
    assert np.array_equal(out.clean, expected)
    assert out.faulted is out.clean and out.valid.all()


def test_resampled_run_equals_run_of_the_interpolated_input_whatever_the_batching():
    n_src = 400
    rng = np.random.default_rng(2)
    ts = np.arange(n_src, dtype=np.int64) * 1_000_000  # 1 kHz source
    xs = np.cumsum(rng.standard_normal((n_src, 3)), axis=0)
    tt = ts[::5]
    temps = 25.0 + np.cumsum(rng.standard_normal(tt.size))
    t = np.arange(1, 3000, dtype=np.int64) * DT_NS
    plain = _gyro_chain().run(interp_sorted(t, ts, xs), t, interp_sorted(t, tt, temps))
    chain = _gyro_chain()
    cuts = [0, 1, 2, 9, 700, 701, 2999]
    parts = [chain.run_resampled(ts, xs, t[a:b], tt, temps).clean for a, b in zip(cuts[:-1], cuts[1:], strict=True)]
    assert np.array_equal(np.vstack(parts), plain.clean)


def test_resampled_run_checks_its_sources():
    chain = _gyro_chain()
    t = np.array([DT_NS], dtype=np.int64)
    with pytest.raises(SensorError, match="x_src: expected shape"):
        chain.run_resampled(np.arange(3), np.zeros((3, 2)), t, np.arange(3), np.zeros(3))
    with pytest.raises(SensorError, match="temp_src: expected one value per temp_t_ns"):
        chain.run_resampled(np.arange(3), np.zeros((3, 3)), t, np.arange(3), np.zeros(2))
    with pytest.raises(SensorError, match="temp_degc: the gyro chain has temperature coefficients"):
        chain.run_resampled(np.arange(3), np.zeros((3, 3)), t)
