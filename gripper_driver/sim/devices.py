"""Servo electrics and sensor read-out: what the gripper's hardware reports. Pure numpy.

Servo datasheet constants (ROBOTIS e-Manual, "Specifications" tables, at 12.0 V supply):

| servo | stall torque | stall current | no-load speed |
|---|---|---|---|
| XC430-W150-T (4-finger gripper) | 1.6 N·m | 1.4 A | 106 rev/min |
| XL430-W250-T (2-finger gripper) | 1.5 N·m | 1.4 A | 61 rev/min (the 2XL430-W250 table) |

A DC motor behind a gearbox, driven by PWM duty u from the supply: armature current
I = I_stall (u − ω/ω₀) and output torque τ = τ_stall (u − ω/ω₀), so the servo reports
current I = I_stall τm/τ_stall and PWM u = τm/τ_stall + ω/ω₀ (clipped to ±1) for the
torque τm its position controller commands (eq. 6 of the 2020 paper). The back-EMF term
is also the servo's viscous damping seen at the output, B_m = τ_stall/ω₀ (eq. 5).
These two servos have no current register (their control table reports Present Load in
0.1 % of the maximum torque); the current the driver publishes is that load times the
stall current, so it comes in steps of 0.1 % of I_stall (1.4 mA). Present PWM comes in
units of 1/885 (885 = 100 %).

Sensors: servo encoder 12 bit per turn (0.088°); the 2-finger gripper's potentiometers
through the Arduino's 10-bit ADC at 0.26° per count (2020 paper, section 4); the
4-finger gripper's AS5048A magnetic encoders, 14 bit per turn (0.022°). The noise levels
(`Sensor.noise`) are assumptions of this simulator: about one count rms for the encoders,
half a count for the ADC, 1.5 counts (2 mA) for the current reading.
"""
import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ServoModel:
    name: str
    stall_torque: float      # N·m at the supply voltage
    stall_current: float     # A
    no_load_speed: float     # rad/s
    supply_voltage: float    # V
    pwm_unit: float = 1 / 885       # duty per count of Present PWM

    @property
    def current_unit(self) -> float:
        """A per count of Present Load (0.1 % of the stall current)."""
        return 1e-3 * self.stall_current

    @property
    def back_emf_damping(self) -> float:
        """B_m = τ_stall / ω₀ [N·m·s/rad]."""
        return self.stall_torque / self.no_load_speed

    def current(self, torque):
        return self.stall_current * np.asarray(torque) / self.stall_torque

    def pwm(self, torque, speed):
        return np.clip(np.asarray(torque) / self.stall_torque + np.asarray(speed) / self.no_load_speed,
                       -1.0, 1.0)


RPM = 2 * math.pi / 60
SERVOS = {
    'XC430-W150': ServoModel('XC430-W150', 1.6, 1.4, 106 * RPM, 12.0),
    'XL430-W250': ServoModel('XL430-W250', 1.5, 1.4, 61 * RPM, 12.0),
}


def servo_model(name: str) -> ServoModel:
    try:
        return SERVOS[name]
    except KeyError:
        raise ValueError(f'no datasheet constants for actuator {name!r}; known: {sorted(SERVOS)}') from None


@dataclass(frozen=True)
class Sensor:
    resolution: float   # one count [rad] (or [A], [-])
    noise: float        # rms noise in counts

    def read(self, value, rng, quantise=True, noisy=True):
        value = np.asarray(value, dtype=float)
        if noisy and self.noise > 0:
            value = value + rng.normal(0.0, self.noise * self.resolution, value.shape)
        if quantise:
            value = np.round(value / self.resolution) * self.resolution
        return value


SERVO_ENCODER = Sensor(2 * math.pi / 4096, 1.0)
AS5048A = Sensor(2 * math.pi / 16384, 1.0)
POTENTIOMETER_ADC = Sensor(math.radians(0.26), 0.5)
