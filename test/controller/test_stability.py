"""The arm-person loop's stability: the analysis (compliance_controller.stability) and the
closed loop over the envelope's grid, through the supervisor and the law.

The grid: a person of lateral stiffness 0.3-5 kN/m (and k r^2 about the grasp's Z), with and
without damping, loop delays 0-50 ms, at the defaults. Outside it (a stiffer person, a
longer delay) the loop rings: the supervisor's ringing monitor halves the gains, and stops
the arm if it goes on ringing; far outside, the oscillation doubles each half cycle and the
force limit stops it first.

The grid runs on the simulated Panda (test.support.arm_loop: arm_sim's MuJoCo arm behind its
Servo-like interface, with its joint controllers' lag and its give under the person's force);
the runs outside the envelope, which test the supervisor against the linear model's margins,
on the kinematic integrator the analysis assumes."""
import math

import numpy as np
import pytest

from compliance_controller import stability as st
from compliance_controller.law import SPEC, ComplianceLaw, ComplianceParams
from compliance_controller.safety import FORCE_LIMIT, LATCHED, OSCILLATION, RUNNING, SafetyLimits, Supervisor
from test.support.arm_loop import PandaPersonLoop
from test.support.closed_loop import ArmPersonLoop, PersonAxis, run_supervised

DEFAULTS = ComplianceParams()
STIFFNESSES = (300.0, 1000.0, 3000.0, 5000.0)
DELAYS = (0.0, 0.02, 0.05)
START_FORCE = 20.0     # [N] the person's first pull: a third of the force limit
START_TORQUE = 1.0     # [N m]


def test_the_margins_fall_toward_the_envelope_corner_and_the_defaults_keep_two_there():
    for axis, gain in (('force_x', DEFAULTS.gain[0]), ('torque_z', DEFAULTS.gain[2])):
        loop = st.Loop(gain, DEFAULTS.lowpass_cutoff_hz)
        torque = axis.startswith('torque')
        scale = st.LEVER ** 2 if torque else 1.0
        margins = {(k, d, b): st.gain_margin(loop, k * scale, d, b * scale)
                   for k in STIFFNESSES for d in DELAYS for b in (0.0, 25.0, st.DAMPING_MAX)}
        worst = min(margins, key=margins.get)
        assert worst == (st.STIFFNESS_MAX, st.DELAY_MAX, 0.0)
        assert margins[worst] == pytest.approx(st.envelope_margin(loop, torque))
        assert margins[worst] >= st.GAIN_MARGIN
        assert st.phase_margin(loop, st.envelope_stiffness(torque), st.DELAY_MAX) > math.radians(40)


def test_the_gain_margin_is_where_the_loop_really_goes_unstable():
    # At GM = 1 exactly the Nyquist plot passes through -1: |G| = 1 with phase -pi.
    loop = st.Loop(st.max_gain(5.0, 0.0, False, margin=1.0), 5.0)
    tau = st.effective_delay(st.DELAY_MAX)
    w = st.phase_crossover(loop, st.STIFFNESS_MAX, tau)
    g = st.loop_response(loop, st.STIFFNESS_MAX, tau, w)
    assert g == pytest.approx(-1.0 + 0j, abs=1e-6)


def test_the_gain_ranges_are_the_envelope_s_highest_gains():
    force, torque = SPEC['force_x.gain'].bounds[1], SPEC['torque_z.gain'].bounds[1]
    assert force <= st.max_gain(50.0, 0.0, False) < force * 1.01
    assert torque <= st.max_gain(50.0, 0.0, True) < torque * 1.01


def the_run(stiffness, damping, delay, duration, params=DEFAULTS, limits=None):
    lateral = PersonAxis(stiffness, damping, START_FORCE / stiffness)
    k_r, b_r = stiffness * st.LEVER ** 2, damping * st.LEVER ** 2
    twist = PersonAxis(k_r, b_r, START_TORQUE / k_r)
    supervisor = Supervisor(ComplianceLaw(params), limits or SafetyLimits())
    return run_supervised(supervisor, PandaPersonLoop(lateral, twist), duration, delay)


def reversals(velocity, threshold):
    """Sign changes of a velocity beyond a threshold (zero in between does not count)."""
    signs = np.sign(velocity[np.abs(velocity) > threshold])
    return int(np.count_nonzero(np.diff(signs)))


@pytest.mark.parametrize('stiffness', STIFFNESSES)
@pytest.mark.parametrize('delay', DELAYS)
@pytest.mark.parametrize('damping', (0.0, st.DAMPING_MAX))
def test_no_sustained_oscillation_over_the_grid_at_the_defaults(stiffness, damping, delay):
    # The slowest corner, 300 N/m: tau = 1 / (K k) = 1.7 s, inside the deadband after
    # tau ln(20 N / 0.75 N) = 5.5 s; the run goes on to 9 s.
    run = the_run(stiffness, damping, delay, duration=9.0)
    assert all(state == RUNNING for state in run.states)          # no stop, no ringing
    assert np.all(run.gain_scales == 1.0)
    late = run.times > 6.5
    assert np.all(np.abs(run.wrenches[late, 0]) <= DEFAULTS.deadband[0])
    assert np.all(np.abs(run.wrenches[late, 2]) <= DEFAULTS.deadband[2])
    assert np.all(run.twists[late] == 0.0)                        # settled: nothing moves
    # At most one overshoot per axis on the way (a damped loop), not a train of them.
    assert reversals(run.twists[:, 0], 0.002) <= 1
    assert reversals(run.twists[:, 5], 0.005) <= 1


def outside(stiffness, delay, start_force):
    lateral = PersonAxis(stiffness, 0.0, start_force / stiffness)
    k_r = stiffness * st.LEVER ** 2
    twist = PersonAxis(k_r, 0.0, 0.01 * start_force / k_r)
    supervisor = Supervisor(ComplianceLaw(DEFAULTS), SafetyLimits())
    return supervisor, run_supervised(supervisor, ArmPersonLoop(lateral, twist), 15.0, delay)


@pytest.mark.parametrize('stiffness, delay, start_force', [
    (15000.0, 0.05, 20.0),     # margin 0.73: rings at 3 Hz; halved, 1.46: settles
    (3000.0, 0.30, 20.0),      # margin 0.79 with a 0.3 s delay: rings slowly (0.7 Hz) and grows
])
def test_outside_the_envelope_the_ringing_monitor_halves_the_gains_and_the_loop_settles(
        stiffness, delay, start_force):
    supervisor, run = outside(stiffness, delay, start_force)
    assert st.gain_margin(st.Loop(DEFAULTS.gain[0], DEFAULTS.lowpass_cutoff_hz), stiffness, delay) < 1.0
    assert run.gain_scales[-1] == 0.5 and supervisor.faults.total() == 0
    assert np.all(np.abs(run.wrenches[:, 0]) < SafetyLimits().force_limit)
    late = run.times > 12.0
    assert np.all(np.abs(run.wrenches[late, 0]) <= DEFAULTS.deadband[0]) and np.all(run.twists[late] == 0.0)


def test_outside_the_envelope_a_ringing_that_goes_on_after_halving_stops_the_arm():
    # Margin 0.55, halved 1.1: barely stable in the linear model; the acceleration limit's lag
    # and the harness's extra tick of delay keep it ringing.
    supervisor, run = outside(8000.0, 0.15, 5.0)
    lowered = int(np.argmax(run.gain_scales < 1.0))
    assert supervisor.stop_reason == OSCILLATION and supervisor.faults.total() == 1
    stopped = run.states.index(LATCHED)
    assert lowered < stopped
    # The ramp (80 ms at most) and the 150 ms in flight to the arm, then still.
    assert np.all(run.twists[stopped + 8 + 15 + 1:] == 0.0)
    assert np.all(np.abs(run.wrenches[:, 0]) < SafetyLimits().force_limit)


def test_far_outside_the_envelope_the_force_limit_is_the_backstop():
    supervisor, run = outside(25000.0, 0.05, 20.0)  # margin 0.44: doubles every half cycle
    assert supervisor.stop_reason == FORCE_LIMIT and run.states[-1] == LATCHED
    assert np.all(run.twists[run.states.index(LATCHED) + 5 + 1:] == 0.0)   # after the 50 ms in flight


def test_the_issue_s_ringing_configurations_are_now_refused():
    with pytest.raises(ValueError, match='gain'):
        ComplianceParams(gain=(0.02, 0.02, 0.5))                  # the old defaults
    with pytest.raises(ValueError, match='gain'):
        ComplianceParams(gain=(0.05, 0.02, 0.5), lowpass_cutoff_hz=0.5)
