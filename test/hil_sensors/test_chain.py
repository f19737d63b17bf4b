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


@pytest.mark.parametrize("model, delay_samples", [("static", 0.5), ("second_order", 0.0), ("second_order", 0.8),
                                                  ("second_order", 1.15), ("second_order", 2.3),
                                                  ("second_order", 4.6)])
def test_the_compiled_filter_equals_lfilter_batch_by_batch_for_every_filter_length(model, delay_samples):
    # 2 to 8 taps: the memories the pass keeps in registers (up to four) and those past them
    import dataclasses

    from scipy import signal

    base = load_chip("icm20689").gyro.chain
    dyn = dataclasses.replace(base.dynamics, model=model, delay_s=delay_samples / FS_HZ,
                              natural_frequency_hz=None if model == "static" else 900.0)
    cfg = dataclasses.replace(base, dynamics=dyn)
    t, x, temp = _inputs(2000)
    chain = MeasurementChain(cfg, FS_HZ, np.random.default_rng(5))
    cuts = [0, 1, 5, 1200, 2000]
    out = np.vstack([chain.run(x[a:b], t[a:b], temp[a:b]).clean for a, b in zip(cuts[:-1], cuts[1:], strict=True)])
    twin = MeasurementChain(cfg, FS_HZ, np.random.default_rng(5))
    filt = twin._dynamics
    zi = signal.lfilter_zi(filt._b, filt._a)[:, None] * x[0][None, :]
    y, _ = signal.lfilter(filt._b, filt._a, x, axis=0, zi=zi)
    assert len(filt.taps_b) == {("static", 0.5): 2, ("second_order", 0.0): 3, ("second_order", 0.8): 4,
                                ("second_order", 1.15): 5, ("second_order", 2.3): 6,
                                ("second_order", 4.6): 8}[(model, delay_samples)]
    yc = twin._scale.apply(y, temp)
    bc = twin._bias.random_part(len(t)) + twin._bias.temperature_part(temp)
    expected = output_stages(yc + bc + twin._noise.draw(len(t)), twin._dead, twin._sat, twin._quant)
    assert np.array_equal(out, expected)


def test_resampled_run_writes_its_clean_output_into_the_array_given():
    ts = np.arange(50, dtype=np.int64) * 1_000_000
    xs = np.cumsum(np.random.default_rng(3).standard_normal((50, 3)), axis=0)
    t = np.arange(1, 300, dtype=np.int64) * DT_NS
    temps = np.full(50, 30.0)
    block = np.full(3 * t.size + 7, -1.0)
    buf = block[:3 * t.size].reshape(t.size, 3)
    out = _gyro_chain().run_resampled(ts, xs, t, ts, temps, clean_out=buf)
    assert out.clean is buf and np.all(block[3 * t.size:] == -1.0)
    assert np.array_equal(buf, _gyro_chain().run_resampled(ts, xs, t, ts, temps).clean)
    with pytest.raises(SensorError, match="clean_out: expected a writeable C-contiguous float64"):
        _gyro_chain().run_resampled(ts, xs, t, ts, temps, clean_out=np.zeros((t.size, 2)))
    with pytest.raises(SensorError, match="clean_out: expected a writeable C-contiguous float64"):
        _gyro_chain().run_resampled(ts, xs, t, ts, temps, clean_out=np.zeros((3, t.size)).T)
