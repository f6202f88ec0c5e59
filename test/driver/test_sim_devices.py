"""The simulated servo electrics and sensors against the datasheet model they state."""
import math

import numpy as np
import pytest

from gripper_driver.sim.devices import AS5048A, SERVO_ENCODER, Sensor, servo_model

XC430 = servo_model('XC430-W150')


def test_servo_current_and_pwm_follow_the_dc_motor_model():
    # I = I_stall tau / tau_stall; u = tau / tau_stall + omega / omega_0, clipped to +-1
    assert XC430.current(0.8) == pytest.approx(1.4 * 0.8 / 1.6)
    assert XC430.current(-1.6) == pytest.approx(-1.4)
    omega0 = 106 * 2 * math.pi / 60
    assert XC430.pwm(0.4, 0.1 * omega0) == pytest.approx(0.25 + 0.1)
    assert XC430.pwm(-0.4, -0.2 * omega0) == pytest.approx(-0.45)
    assert XC430.pwm(3.2, 0.0) == 1.0 and XC430.pwm(-3.2, 0.0) == -1.0
    assert XC430.pwm(1.6, -0.5 * omega0) == pytest.approx(0.5)
    assert XC430.back_emf_damping == pytest.approx(1.6 / omega0)
    assert XC430.current_unit == pytest.approx(1.4e-3)


def test_an_actuator_without_datasheet_constants_is_a_clear_error():
    with pytest.raises(ValueError, match="no datasheet constants for actuator 'MX-28'; known: "):
        servo_model('MX-28')


def test_a_sensor_reads_whole_counts_around_the_value_with_its_rms_noise():
    rng = np.random.default_rng(4)
    value = np.full(20000, 0.3)
    ideal = SERVO_ENCODER.read(value, rng, noisy=False)
    assert np.all(ideal == np.round(0.3 / SERVO_ENCODER.resolution) * SERVO_ENCODER.resolution)
    assert np.all(SERVO_ENCODER.read(value, rng, quantise=False, noisy=False) == value)
    noisy = AS5048A.read(value, rng, quantise=False)
    # one count rms, zero mean: the 20000-sample mean within 4 standard errors
    assert np.std(noisy) == pytest.approx(AS5048A.resolution, rel=0.03)
    assert abs(np.mean(noisy) - 0.3) < 4 * AS5048A.resolution / math.sqrt(value.size)
    counts = AS5048A.read(value, rng) / AS5048A.resolution
    assert np.allclose(counts, np.round(counts), atol=1e-9) and counts.shape == value.shape
    silent = Sensor(0.01, 0.0)
    assert silent.read([0.123], rng).tolist() == pytest.approx([0.12])
    assert silent.read(2, rng) == pytest.approx(2.0) and silent.read(2, rng).dtype == float


def test_a_noiseless_sensor_draws_nothing_from_the_random_generator():
    # (so switching one sensor's noise off leaves every other noise of a seeded run as it was)
    rng, fresh = np.random.default_rng(9), np.random.default_rng(9)
    Sensor(0.01, 0.0).read(np.ones(5), rng)
    assert rng.random() == fresh.random()
