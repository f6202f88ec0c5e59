"""A frozen sensor (bit-identical joints for longer than a real one holds them) is a fault
the driver reports, live, with the V8 emulator on a real pseudo-terminal."""
import numpy as np
from diagnostic_msgs.msg import DiagnosticArray

from msg_conventions import names
from msg_conventions.frozen import FROZEN_AFTER, FrozenSignal
from phri_live.emulators import PtyPort, V8Emulator, v8_degrees_from_bag
from test.driver.test_driver_node import DRIVER, Probe
from test.support.rosutil import NodeProcess

ERROR = b'\x02'


def test_the_detector_needs_the_same_bytes_for_longer_than_its_threshold():
    frozen = FrozenSignal()
    values = np.array([0.1, 0.2, 0.3])
    assert not any(frozen.update(values, t) for t in np.arange(0.0, FROZEN_AFTER, 0.01))
    assert frozen.update(values, FROZEN_AFTER + 0.01)
    assert not frozen.update(values + 1e-12, FROZEN_AFTER + 0.02)   # one bit of change: alive
    assert not frozen.update(values + 1e-12, 2 * FROZEN_AFTER)


def test_bit_identical_lines_from_the_firmware_are_reported_as_a_frozen_sensor(tmp_path):
    path = tmp_path / 'ttyV8'
    moving = v8_degrees_from_bag('bags/real/interT1')[700:900]
    stuck = np.repeat(moving[-1:], 300, axis=0)            # the firmware resends its last line
    with Probe() as probe, NodeProcess(DRIVER, {'protocol': 'taislab_v8', 'port': str(path),
                                                'diagnostics_period': 0.2}) as driver:
        statuses = []
        probe.node.create_subscription(DiagnosticArray, names.DIAGNOSTICS,
                                       lambda m: statuses.extend(m.status), 10)
        port = PtyPort(path)
        emulator = V8Emulator(port, np.concatenate([moving, stuck]), rate=100, loop=False).start()
        try:
            def frozen_reported():
                return any('gripper_driver' in s.name and s.level == ERROR and 'frozen sensor' in s.message
                           for s in statuses)
            assert probe.wait_until(frozen_reported, 20), driver.text()
            moving_reports = [s for s in statuses if 'gripper_driver' in s.name]
            assert moving_reports
            assert 'frozen sensor' in driver.text()               # logged once
            assert driver.text().count('frozen sensor') == 1
        finally:
            emulator.stop()
