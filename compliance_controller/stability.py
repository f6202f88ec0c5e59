"""Stability of the arm-person loop under the admittance law: margins and the envelope.

Per axis the law commands v = K f, through a first-order low-pass (time constant
T_f = 1 / (2 pi f_c)) and the admittance's virtual mass (v -> K f with time constant
T_m = M K). The arm integrates v into the grasp's position x; the person holds the forearm
with a spring k and a damper b toward a target, so f = k e + b de/dt with e = x_t - x. Between
the sample and the arm's motion lies a transport delay L, and the controller holds each
command for one sample period T_s (a zero-order hold: on average T_s / 2 more delay). The
open loop from the error to the arm's velocity is

    G(s) = K (k + b s) exp(-s tau) / (s (1 + s T_f) (1 + s T_m)),     tau = L + T_s / 2

a type-1 loop: an integrator (the arm) times a gain K k, two lags and a delay. For b = 0
its phase falls monotonically, -pi/2 - w tau - atan(w T_f) - atan(w T_m), and crosses -pi at
the one frequency w_180 where

    w_180 tau + atan(w_180 T_f) + atan(w_180 T_m) = pi / 2,

where |G| = K k / (w_180 |1 + j w_180 T_f| |1 + j w_180 T_m|). The loop is stable (Nyquist)
iff that is below 1, and the gain margin is its inverse:

    GM = w_180 |1 + j w_180 T_f| |1 + j w_180 T_m| / (K k).

GM falls with K, k, L, T_f and T_m, so over an envelope of people (k <= k_max) and delays
(L <= L_max) the worst case is its corner (k_max, L_max), and a parameter set is safe for the
whole envelope when its GM there is at least GAIN_MARGIN. The person's damping b adds a zero
at k / b: phase lead that raises the margin of a stiff person (at the corner b = 50 N s/m
raises it by 16 %) and lowers that of a soft one, whose margin is large anyway (over 15 at
300 N/m); over k in [300, 5000] N/m, L in [0, 50] ms, b in [0, 50] N s/m the smallest margin
is the corner's with b = 0 (`gain_margin` takes b; the tests sweep it). K b < 1 keeps the
high-frequency loop gain below one whatever k is.

The torque axis is the same loop in angle: a person's rotational stiffness about the grasp
is their lateral stiffness at a lever, k_r = k r^2, with r = LEVER (0.25 m, the grasp to
about the elbow, the same lever the speed limits use).

GAIN_MARGIN = 2 (6 dB): the loop tolerates twice the envelope's stiffness (or the gain
doubled) before it rings, room for what the linear model leaves out (the acceleration
limit's lag, the estimator's own dynamics, timing jitter).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

# The envelope the parameter ranges are derived for (docs/stability.md).
STIFFNESS_MIN = 300.0      # [N/m] a relaxed forearm
STIFFNESS_MAX = 5000.0     # [N/m] a braced one
DAMPING_MAX = 50.0         # [N s/m]
DELAY_MAX = 0.050          # [s] sample to arm motion
SAMPLE_PERIOD = 0.010      # [s] the 100 Hz of the slowest driver protocol
LEVER = 0.25               # [m] rotational stiffness k r^2
GAIN_MARGIN = 2.0


@dataclass(frozen=True)
class Loop:
    """One axis of the loop: admittance gain K, low-pass cut-off, virtual mass M."""

    gain: float
    cutoff_hz: float
    virtual_mass: float = 0.0

    @property
    def filter_lag(self) -> float:
        return 1.0 / (2.0 * math.pi * self.cutoff_hz)

    @property
    def mass_lag(self) -> float:
        return self.virtual_mass * self.gain


def effective_delay(delay: float, sample_period: float = SAMPLE_PERIOD) -> float:
    """The effective delay tau = L + T_s / 2 (the zero-order hold adds half a period)."""
    return delay + 0.5 * sample_period


def loop_response(loop: Loop, stiffness: float, tau: float, omega: float,
                  damping: float = 0.0) -> complex:
    """G(j omega)."""
    s = 1j * omega
    return (loop.gain * (stiffness + damping * s) * complex(math.cos(-omega * tau), math.sin(-omega * tau))
            / (s * (1 + s * loop.filter_lag) * (1 + s * loop.mass_lag)))


def phase_crossover(loop: Loop, stiffness: float, tau: float, damping: float = 0.0) -> float:
    """w_180 [rad/s]: the lowest frequency where G's phase reaches -pi (bisection; the phase
    of G is monotonic for b = 0 and for the envelope's b)."""
    def lag(omega):
        return (omega * tau + math.atan(omega * loop.filter_lag) + math.atan(omega * loop.mass_lag)
                - math.atan(omega * damping / stiffness))
    low, high = 1e-6, 1.0
    while lag(high) < math.pi / 2:
        high *= 2.0
        if high > 1e7:
            return math.inf       # no delay and no lag: the phase never reaches -pi
    for _ in range(100):
        mid = 0.5 * (low + high)
        low, high = (mid, high) if lag(mid) < math.pi / 2 else (low, mid)
    return 0.5 * (low + high)


def gain_margin(loop: Loop, stiffness: float, delay: float, damping: float = 0.0,
                sample_period: float = SAMPLE_PERIOD) -> float:
    """1 / |G(j w_180)|: above 1 the loop is stable, GAIN_MARGIN is the design's minimum."""
    if loop.gain <= 0.0:
        return math.inf
    tau = effective_delay(delay, sample_period)
    omega = phase_crossover(loop, stiffness, tau, damping)
    if math.isinf(omega):
        return math.inf
    return 1.0 / abs(loop_response(loop, stiffness, tau, omega, damping))


def phase_margin(loop: Loop, stiffness: float, delay: float, damping: float = 0.0,
                 sample_period: float = SAMPLE_PERIOD) -> float:
    """The phase margin pi + arg G(j w_c) at the gain crossover |G| = 1 [rad]."""
    tau = effective_delay(delay, sample_period)
    low, high = 1e-6, 1e6
    for _ in range(200):
        mid = math.sqrt(low * high)
        low, high = (mid, high) if abs(loop_response(loop, stiffness, tau, mid, damping)) > 1 else (low, mid)
    omega = math.sqrt(low * high)
    phase = (-math.pi / 2 - omega * tau - math.atan(omega * loop.filter_lag)
             - math.atan(omega * loop.mass_lag) + math.atan(omega * damping / stiffness))
    return math.pi + phase


def envelope_stiffness(torque_axis: bool) -> float:
    """The envelope's stiffest person on an axis [N/m, or N m/rad for the torque axis]."""
    return STIFFNESS_MAX * LEVER ** 2 if torque_axis else STIFFNESS_MAX


def envelope_margin(loop: Loop, torque_axis: bool) -> float:
    """The gain margin at the envelope's worst corner (stiffest person, longest delay)."""
    return gain_margin(loop, envelope_stiffness(torque_axis), DELAY_MAX)


def max_gain(cutoff_hz: float, virtual_mass: float, torque_axis: bool,
             margin: float = GAIN_MARGIN) -> float:
    """The largest K whose envelope margin is `margin` (bisection: the margin falls with K)."""
    low, high = 0.0, 10.0
    for _ in range(100):
        mid = 0.5 * (low + high)
        ok = envelope_margin(Loop(mid, cutoff_hz, virtual_mass), torque_axis) >= margin
        low, high = (mid, high) if ok else (low, mid)
    return low


def envelope_violation(axis: str, gain: float, cutoff_hz: float, virtual_mass: float) -> str | None:
    """Why an axis' parameters leave the stability envelope, or None when they keep it."""
    torque_axis = axis.startswith('torque')
    margin = envelope_margin(Loop(gain, cutoff_hz, virtual_mass), torque_axis)
    if margin >= GAIN_MARGIN:
        return None
    unit = 'rad/s/(N m)' if torque_axis else 'm/s/N'
    limit = max_gain(cutoff_hz, virtual_mass, torque_axis)
    stiff = f'{envelope_stiffness(torque_axis):.0f} {"N m/rad" if torque_axis else "N/m"}'
    return (f'{axis}: gain {gain:g} {unit} with a {cutoff_hz:g} Hz low-pass and virtual mass '
            f'{virtual_mass:g} leaves a gain margin of {margin:.2f} against a {stiff} person at '
            f'{DELAY_MAX * 1e3:.0f} ms delay (needs >= {GAIN_MARGIN:g}: gain <= {limit:.4g} {unit})')
