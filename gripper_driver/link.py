"""A serial port that survives pulled cables: open, read, reopen, in one reader thread.

The link owns the port and a protocol's parser. It hands each decoded sample to a
callback with its stamp, writes commands, and sends the protocol's keepalive. A missing
port is retried every `reconnect_period` with one log line; a read error (a pulled USB
cable, a closed pseudo-terminal) closes the port and starts the retries again at once; a
device that stays silent for `silence_timeout` is reported as such. Corrupt input is dropped
by the parser, counted by cause and logged once per cause. Any other error in the reader
thread (a library's, a bug) never ends it silently: the link reports `reader_failed`
(an ERROR in /diagnostics, one log line per distinct error) and starts over after
`reconnect_period`.

Stamps: the time the read returned, minus the wire time of the bytes that came after the
sample and of the sample itself (10 bits per byte at the baud rate): an estimate of when
the device started sending it, distinct for every sample of a burst. Stamps strictly
increase.
"""
import logging
import os
import select
import threading
import time

import serial

from msg_conventions.params import load_spec

from .backend import Sample
from .protocols.drops import BENIGN
from .stamp_guard import CLOCK_WENT_BACK, StampGuard

# Link states, as diagnostics show them.
WAITING = 'waiting_for_port'
CONNECTED = 'connected'
SILENT = 'silent'
FAILED = 'reader_failed'       # an unexpected error in the reader: reported, then retried
STOPPED = 'stopped'

READ_SIZE = 4096      # bytes per read: more than any burst between two reads at 500 Hz


def _read_available(fd: int, timeout: float) -> bytes:
    """What the port holds, as soon as it holds anything; b'' after `timeout` s of nothing.
    One select and one read per call (pyserial's read asks for the waiting bytes first and
    loops in Python: a fifth of a sample's time at 500 Hz). A port that reports data and
    gives none was closed or pulled: SerialException, as pyserial raises it."""
    ready, _, _ = select.select((fd,), (), (), timeout)
    if not ready:
        return b''
    data = os.read(fd, READ_SIZE)
    if not data:
        raise serial.SerialException('device reports readiness to read but returned no data '
                                     '(device disconnected?)')
    return data


_DEFAULTS = load_spec('gripper_driver').defaults()   # gripper_driver/parameters.yaml


class SerialLink:

    def __init__(self, port: str, baud: int, protocol, on_sample, logger=None,
                 now_ns=time.time_ns, reconnect_period: float = _DEFAULTS['reconnect_period'],
                 silence_timeout: float = _DEFAULTS['silence_timeout'],
                 read_timeout: float = 0.02):
        self.port = port
        self.baud = baud
        self.protocol = protocol
        self.parser = protocol.parser()
        self.on_sample = on_sample
        self.log = logger or logging.getLogger('gripper_driver.link')
        self.now_ns = now_ns
        self.reconnect_period = reconnect_period
        self.silence_timeout = silence_timeout
        self.read_timeout = read_timeout
        self.byte_ns = 10e9 / baud
        self.state = STOPPED
        self.last_error = ''
        self.last_error_time = -float('inf')    # time.monotonic() of last_error
        self.samples = 0
        self.bytes_received = 0
        self.connects = 0
        self.losses = 0
        self.callback_errors = 0
        self.reader_failures = 0
        self.parser.drops.on_first = self._log_first_drop
        self._serial: serial.Serial | None = None
        self._write_lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.stamps = StampGuard()
        self._final, self._final_sent = None, False
        self._open_error_logged = ''

    # -- control ---------------------------------------------------------------------------

    def start(self):
        self._stop.clear()
        self.state = WAITING
        self._thread = threading.Thread(target=self._run, name=f'serial {self.port}', daemon=True)
        self._thread.start()

    def stop(self, final: bytes | None = None) -> bool:
        """Stop reading; `final` (e.g. a relax command) is the last thing written before the
        port closes. Returns whether `final` went out."""
        self._final, self._final_sent = final, False
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5)
        self.state = STOPPED
        return self._final_sent

    def write(self, data: bytes) -> bool:
        """Send bytes now; False (and last_error set) when the port is not open or fails."""
        with self._write_lock:
            port = self._serial
            if port is None:
                self._error(f'cannot send a command: {self.port} is not open ({self.state})')
                return False
            try:
                port.write(data)
                port.flush()
            except (serial.SerialException, OSError) as exc:
                self._error(f'write to {self.port} failed: {exc}')
                return False
        return True

    def _error(self, message: str):
        self.last_error, self.last_error_time = message, time.monotonic()

    # -- reader thread ---------------------------------------------------------------------

    def _run(self):
        failure_logged = ''
        while not self._stop.is_set():
            try:
                self._connect_and_serve()
            except Exception as exc:   # never end silently: report, wait, retry
                self.reader_failures += 1
                self.state = FAILED
                self._error(f'serial reader failed: {type(exc).__name__}: {exc}')
                if self.last_error != failure_logged:
                    failure_logged = self.last_error
                    self.log.error(f'{self.last_error}; retrying every {self.reconnect_period:g} s')
                self._stop.wait(self.reconnect_period)

    def _connect_and_serve(self):
        port = self._open()
        if port is None:
            self._stop.wait(self.reconnect_period)
            return
        try:
            self._serve(port)
        except (serial.SerialException, OSError) as exc:
            self.losses += 1
            self._error(f'link lost on {self.port}: {exc}')
            self.log.error(f'{self.last_error}; reopening every {self.reconnect_period:g} s')
        finally:
            if self._stop.is_set() and self._final is not None:
                self._final_sent = self.write(self._final)
            with self._write_lock:
                self._serial = None
                try:
                    port.close()
                except (serial.SerialException, OSError):
                    pass
        if not self._stop.is_set():
            self.state = WAITING

    def _log_first_drop(self, cause: str, detail: str):
        """Corrupt input is logged once per cause, then only counted (in /diagnostics)."""
        message = (f'{self.port}: dropping input ({cause}): {detail}; further ones of this kind '
                   'are counted in /diagnostics, not logged')
        # (two call sites: rclpy refuses one call site logging at two severities)
        if cause in BENIGN:
            self.log.info(message)
        else:
            self.log.warning(message)

    def _open(self) -> serial.Serial | None:
        try:
            port = serial.Serial(self.port, self.baud, timeout=self.read_timeout,
                                 write_timeout=0.2, exclusive=True)
        except (serial.SerialException, OSError, ValueError, OverflowError) as exc:
            message = f'port {self.port} not available ({exc})'
            if message != self._open_error_logged:   # one line per distinct reason, not per retry
                self._open_error_logged = message
                self.log.warning(f'{message}; retrying every {self.reconnect_period:g} s')
            self._error(message)
            return None
        self._open_error_logged = ''
        self.connects += 1
        self.parser.reset()
        with self._write_lock:
            self._serial = port
        self.state = CONNECTED
        self.log.info(f'opened {self.port} at {self.baud} baud ({self.protocol.name})')
        return port

    def _serve(self, port: serial.Serial):
        last_data = time.monotonic()
        period = self.protocol.keepalive_period
        next_keepalive = time.monotonic()
        fd = port.fileno()
        while not self._stop.is_set():
            data = _read_available(fd, self.read_timeout)
            now = time.monotonic()
            if data:
                self._received(data, self.now_ns())
                last_data = now
                if self.state == SILENT:
                    self.log.info(f'{self.port}: data again after silence')
                self.state = CONNECTED
            elif self.state != SILENT and now - last_data > self.silence_timeout:
                self.state = SILENT
                self._error(f'no data from {self.port} for {self.silence_timeout:g} s')
                self.log.warning(f'{self.last_error} (port open; device silent or hung)')
            if period is not None and now >= next_keepalive:
                next_keepalive = now + period
                self.write(self.protocol.keepalive())

    def _received(self, data: bytes, read_ns: int):
        self.bytes_received += len(data)
        parsed = list(self.parser.feed(data))
        for i, decoded in enumerate(parsed):
            trailing = len(data) - decoded.end_offset + decoded.n_bytes
            stamp = self.stamps.stamp(int(read_ns - trailing * self.byte_ns), read_ns)
            if stamp is None:
                self.parser.drops.drop(CLOCK_WENT_BACK, 'the clock reads no later than the last '
                                       'sample: it stepped back; sample not published')
                continue
            self.samples += 1
            sample = Sample(stamp, decoded.joints, decoded.current, decoded.pwm, decoded.device_time,
                            newer=len(parsed) - 1 - i)
            try:
                self.on_sample(sample)
            except Exception as exc:   # a consumer's bug must not kill the link
                self.callback_errors += 1
                if self.callback_errors == 1:
                    self.log.error(f'sample consumer raised {exc!r}; further errors only counted')
