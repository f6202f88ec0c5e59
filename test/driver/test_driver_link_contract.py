"""The serial link's own promises, on a real pseudo-terminal: one link to a port, a clear
refusal to write while no port is open, a consumer's bug counted and logged once, and the
state the link reports once stopped."""
import threading

from gripper_driver.link import CONNECTED, STOPPED, WAITING, SerialLink
from gripper_driver.protocols import make_protocol
from phri_live.emulators import PtyPort, v8_line

BAUD = 500000


class Log:
    """A logger with the interface the link uses; `changed` is set on every line."""

    def __init__(self):
        self.lines = []
        self.changed = threading.Event()

    def _add(self, level, message):
        self.lines.append((level, message))
        self.changed.set()

    def info(self, message): self._add('info', message)
    def warning(self, message): self._add('warning', message)
    def error(self, message): self._add('error', message)

    def wait_for(self, text, timeout=10.0) -> bool:
        """Whether a line containing `text` was logged within `timeout` s."""
        while not any(text in message for _, message in self.lines):
            self.changed.clear()
            if any(text in message for _, message in self.lines):
                return True
            if not self.changed.wait(timeout):
                return False
        return True


def v8_link(path, on_sample=lambda sample: None, log=None):
    return SerialLink(str(path), BAUD, make_protocol('taislab_v8', 4), on_sample, logger=log or Log(),
                      reconnect_period=0.05)


def test_a_link_never_started_refuses_to_write_with_the_reason():
    link = v8_link('/dev/null')
    assert link.write(b'0,0,0,0\n') is False
    assert link.last_error == 'cannot send a command: /dev/null is not open (stopped)'


def test_a_port_one_link_holds_is_refused_to_a_second_link(tmp_path):
    """Two drivers reading one device would each get part of its stream: the port is
    opened exclusively, and the second link keeps waiting with the reason."""
    path = tmp_path / 'ttyV8'
    port = PtyPort(path)
    first_log, second_log = Log(), Log()
    first, second = v8_link(path, log=first_log), v8_link(path, log=second_log)
    try:
        first.start()
        assert first_log.wait_for('opened'), first_log.lines
        assert first.state == CONNECTED
        # its reader never keeps a program alive that exits without stop() (as
        # test_driver_link.py shows in a process of its own)
        assert first._thread.daemon
        second.start()
        assert second_log.wait_for('not available'), second_log.lines
        assert 'Could not exclusively lock port' in second.last_error
        assert second.state == WAITING and second.connects == 0
    finally:
        second.stop()
        first.stop()
        port.close()
    assert first.state == second.state == STOPPED


def test_a_consumer_that_raises_is_counted_every_time_and_logged_once():
    log = Log()

    def broken_consumer(sample):
        raise RuntimeError('consumer bug')

    link = v8_link('/dev/null', broken_consumer, log)
    link._received(b'\r\n', 1_000_000_000)            # past the start-up line, as after an open
    link._received(v8_line([1.0] * 12) * 3, 2_000_000_000)
    assert link.samples == 3 and link.callback_errors == 3
    assert [level for level, message in log.lines if 'consumer raised' in message] == ['error']
