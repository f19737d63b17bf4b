"""The message conventions written once: column builders, and the node messages built from them."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("sensor_msgs.msg", reason="ROS message types not importable (source scripts/env.sh)")

from sensor_msgs.msg import Imu, MagneticField  # noqa: E402

from hil_faults.models.fault import FaultCase  # noqa: E402
from hil_sensors.conversions import (  # noqa: E402
    NOT_PROVIDED,
    ImuMessages,
    Ragged,
    fill,
    imu_batch_columns,
    imu_columns,
    imu_temperature_columns,
    mag_columns,
    mag_msgs,
)
from hil_sensors.models.config import load_chip  # noqa: E402
from hil_sensors.models.imu import ImuModel  # noqa: E402
from hil_sensors.models.mag import MagModel  # noqa: E402
from hil_sensors.models.synthetic import static_truth  # noqa: E402

ACCEL_OFF = FaultCase(fault_id="aoff", target="imu0", quantity="accel", mode="off", onset_s=0.1, duration_s=0.1)


@pytest.fixture(scope="module")
def imu():
    truth = static_truth(0.3)
    model = ImuModel(load_chip("icm20689"), "imu0", [ACCEL_OFF])
    return model, model.measure(truth, truth.t_ns, np.random.default_rng(1))


def test_an_undelivered_accel_is_nan_with_covariance_not_provided_and_the_gyro_still_goes_out(imu):
    model, s = imu
    faulted, clean = imu_columns(s, model.accel_variance, model.gyro_variance)
    gone = ~s.accel_valid
    assert gone.any() and len(faulted) == len(s) == len(clean)  # the gyro is delivered: every sample published
    la = faulted.fields["linear_acceleration"]
    assert np.isnan(la[gone]).all() and np.isfinite(la[~gone]).all()
    assert (faulted.fields["linear_acceleration_covariance"][gone] == NOT_PROVIDED).all()
    assert faulted.fields["linear_acceleration_covariance"][~gone][:, 0] == pytest.approx(model.accel_variance[0])
    # FLU on the topic: the FRD model's z (down) is -z
    assert clean.fields["linear_acceleration"][:, 2] == pytest.approx(-s.clean.accel_frd_mps2[:, 2])


def test_a_node_message_is_the_columns_row(imu):
    model, s = imu
    faulted, _ = imu_columns(s, model.accel_variance, model.gyro_variance)
    k = int(np.flatnonzero(~s.accel_valid)[0])
    m = fill(Imu(), faulted, k, "imu0")
    assert m.header.frame_id == "imu0" and m.header.stamp.sec * 10**9 + m.header.stamp.nanosec == s.t_ns[k]
    assert math.isnan(m.linear_acceleration.x) and m.linear_acceleration_covariance[0] == -1.0
    assert m.orientation.w == 1.0 and m.orientation_covariance[0] == -1.0
    assert m.angular_velocity.x == faulted.fields["angular_velocity"][k, 0]
    stream = ImuMessages("imu0", model.accel_variance, model.gyro_variance, model.gyro_dt_ns,
                         model.accel_dt_ns, "imu0").messages(s)
    for kk, (fm, _, batch, _) in enumerate(stream):  # the reused-object stream carries the same content
        assert fm is not None and batch is not None
        cov = faulted.fields["linear_acceleration_covariance"][kk]
        assert list(fm.linear_acceleration_covariance) == list(cov)
        assert fm.angular_velocity.y == faulted.fields["angular_velocity"][kk, 1]
        assert math.isnan(fm.linear_acceleration.x) == bool(np.isnan(faulted.fields["linear_acceleration"][kk, 0]))


def test_batches_hold_the_chip_samples_of_each_period_and_the_temperature_is_decimated(imu):
    model, s = imu
    faulted, _ = imu_columns(s, model.accel_variance, model.gyro_variance)
    b = imu_batch_columns(s, faulted.rows, model.gyro_dt_ns, model.accel_dt_ns)
    g = b.fields["gyro_frd_radps"]
    assert isinstance(g, Ragged) and (g.counts[1:] == 8).all() and g.row(1).shape == (24,)  # 8 kHz gyro
    block = g.block(np.arange(1, 4), 8)  # the bulk (runner) and per-message (node) views agree
    assert block.shape == (3, 24) and (block[1] == g.row(2)).all()
    temps = imu_temperature_columns(s, model.period_ns, 10, 0.01)
    assert ((temps.t_ns // model.period_ns) % 10 == 0).all() and len(temps) == -(-len(s) // 10)


def test_an_undelivered_mag_sample_is_not_published_its_clean_one_is():
    truth = static_truth(0.5)
    off = FaultCase(fault_id="moff", target="mag0", quantity="mag", mode="off", onset_s=0.2, duration_s=0.1)
    model = MagModel(load_chip("ist8310"), "mag0", [off])
    s = model.measure(truth, np.arange(0, 25) * 20_000_000, np.random.default_rng(2))
    mag, clean = mag_columns(s, model.variance_t2)
    assert len(clean) == len(s) and 0 < len(mag) < len(s) and (mag.rows == np.flatnonzero(s.valid)).all()
    pairs = mag_msgs(s, "mag0", model.variance_t2)
    assert [p[0] is None for p in pairs] == (~s.valid).tolist()
    assert all(isinstance(c, MagneticField) for _, c in pairs)


def test_with_everything_delivered_every_sample_is_published_with_the_noise_covariance():
    truth = static_truth(0.05)
    model = ImuModel(load_chip("icm20689"), "imu0")
    s = model.measure(truth, truth.t_ns, np.random.default_rng(1))
    faulted, clean = imu_columns(s, model.accel_variance, model.gyro_variance)
    cov = faulted.fields["linear_acceleration_covariance"]
    assert len(faulted) == len(s) and cov.shape == (len(s), 9)
    assert (cov[:, [0, 4, 8]] == model.accel_variance).all() and (cov[:, [1, 2, 3, 5, 6, 7]] == 0).all()
