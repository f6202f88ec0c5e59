"""Every one of the six wrench components is judged, the ones the law ignores too: a NaN
or an infinity in any of them stops the arm at once and latches."""
import math

import numpy as np
import pytest

from compliance_controller.law import ComplianceLaw, ComplianceParams
from compliance_controller.safety import LATCHED, NON_FINITE, SafetyLimits, Supervisor

DT = 0.01
EPOCH_NS = 1_765_000_000 * 10**9
FRAME = 'gripper_link'
COMPONENTS = ('force.x', 'force.y', 'force.z', 'torque.x', 'torque.y', 'torque.z')


def running_supervisor():
    """Enabled and moving under a 10 N lateral push; returns (supervisor, clock)."""
    sv = Supervisor(ComplianceLaw(ComplianceParams()), SafetyLimits(), FRAME, False)
    clock = {'mono': 100.0, 'ns': EPOCH_NS}

    def wrench(force, torque):
        clock['mono'] += DT
        clock['ns'] += int(DT * 1e9)
        sv.on_enabling_device(True, b'device', clock['mono'])     # held throughout
        return sv.on_wrench(tuple(force), tuple(torque), FRAME, clock['ns'], b'estimator', clock['ns'], clock['mono'])
    for _ in range(50):
        wrench((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    ok, message, _ = sv.set_enabled(True, clock['mono'])
    assert ok, message
    moving = [wrench((10.0, 0.0, 0.0), (0.0, 0.0, 0.0)) for _ in range(50)]
    assert np.any(moving[-1].twist)
    return sv, wrench


@pytest.mark.parametrize('bad', [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize('component', COMPONENTS)
def test_a_non_finite_value_in_any_component_stops_at_once_and_latches(component, bad):
    sv, wrench = running_supervisor()
    values = [10.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    values[COMPONENTS.index(component)] = bad
    command = wrench(values[:3], values[3:])
    assert command.reason == NON_FINITE and not np.any(command.twist)
    assert sv.state == LATCHED
