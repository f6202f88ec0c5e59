"""Devices on pseudo-terminals, for tests and for running the driver without hardware, and
the hand-guiding enabling device a person holds (`EnablingDevice`, on a ROS node).

`PtyPort` is a pseudo-terminal whose device side is reachable at a fixed path (a symlink),
so it can be unplugged (the pty closes and the path disappears, as a pulled USB cable
does) and plugged in again at the same path. `V8Emulator` plays the taislab_v8 firmware
from recorded joint angles; `build_frame_device` compiles the C reference device of
phri_frame_v1 (firmware/phri_frame) with gcc.

    .venv/bin/python -m phri_live.emulators --bag bags/real/interY1 --port /tmp/gripper_tty
    .venv/bin/gripper_driver --ros-args -r __ns:=/gripper -p protocol:=taislab_v8 -p port:=/tmp/gripper_tty
    .venv/bin/python -m phri_live.emulators --protocol phri_frame_v1 --port /tmp/gripper_tty
"""
import argparse
import os
import signal
import subprocess
import threading
import time
import tty
from pathlib import Path

import numpy as np

from msg_conventions.share import share_path

# The device-side C reference, installed to share/phri_gripper/firmware/phri_frame.
FRAME_SOURCES = share_path('firmware', 'phri_frame')


class PtyPort:
    """The device end of a serial cable: a pty master, its slave linked at `path`."""

    def __init__(self, path):
        self.path = Path(path)
        self.master = None
        self._slave = None
        self.lock = threading.Lock()
        self.plug()

    def plug(self):
        with self.lock:
            if self.master is not None:
                return
            master, slave = os.openpty()
            tty.setraw(slave)             # no echo, no line editing: a plain byte pipe
            os.set_blocking(master, False)
            self.master, self._slave = master, slave   # the slave stays open, as a device does
            tmp = self.path.with_name(self.path.name + '.tmp')
            tmp.unlink(missing_ok=True)
            os.symlink(os.ttyname(slave), tmp)
            os.replace(tmp, self.path)

    def unplug(self):
        """Pull the cable: the path disappears and the host's open port fails."""
        with self.lock:
            if self.master is None:
                return
            self.path.unlink(missing_ok=True)
            os.close(self.master)
            os.close(self._slave)
            self.master = self._slave = None

    @property
    def plugged(self) -> bool:
        return self.master is not None

    def write(self, data: bytes) -> bool:
        """True if every byte went out (a full buffer or a pulled cable loses the rest)."""
        with self.lock:
            if self.master is None:
                return False
            try:
                return os.write(self.master, data) == len(data)
            except (BlockingIOError, OSError):
                return False

    def read(self) -> bytes:
        with self.lock:
            if self.master is None:
                return b''
            try:
                return os.read(self.master, 4096)
            except (BlockingIOError, OSError):
                return b''

    def close(self):
        self.unplug()


def v8_line(degrees) -> bytes:
    """One taislab_v8 line, as the firmware prints it (Arduino print(float): 2 decimals)."""
    return (''.join(f'{v:.2f}\t' for v in degrees) + '\r\n').encode('ascii')


def v8_degrees(joints: np.ndarray) -> np.ndarray:
    """(n, 4, 3) [θa, θ1, θ2] rad -> (n, 12) degrees in the firmware's field order."""
    joints = np.asarray(joints, dtype=float)
    passive = joints[:, :, [2, 1]].reshape(len(joints), 8)      # θ2, θ1 per finger
    return np.degrees(np.concatenate([passive, joints[:, :, 0]], axis=1))


def v8_degrees_from_bag(path) -> np.ndarray:
    from phri_tools.bagio import read_gripper_bag
    joints = read_gripper_bag(path, 4).joints
    return v8_degrees(joints[np.isfinite(joints).all(axis=(1, 2))])


class V8Emulator:
    """Plays the taislab_v8 firmware on a PtyPort: one line per period, commands recorded.

    `sent` holds every line that went out whole, in order; `commands` every command line
    received. `inject(raw)` writes raw bytes between lines; `silent` pauses the device.
    """

    def __init__(self, port: PtyPort, degrees, rate: float = 100.0, loop: bool = True):
        self.port = port
        self.rows = np.asarray(degrees, dtype=float)
        self.period = 1.0 / rate
        self.loop = loop
        self.sent: list[bytes] = []
        self.commands: list[bytes] = []
        self.silent = False
        self._pending = bytearray()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._index = 0
        self._inject: list[bytes] = []

    def start(self):
        self._thread.start()
        return self

    def stop(self):
        self._stop.set()
        self._thread.join(timeout=5)

    def inject(self, raw: bytes):
        """Write raw bytes before the next line (garbage, a truncated line...)."""
        self._inject.append(raw)

    def _run(self):
        next_time = time.monotonic()
        while not self._stop.is_set():
            while self._inject:
                self.port.write(self._inject.pop(0))
            if not self.silent and (self.loop or self._index < len(self.rows)):
                line = v8_line(self.rows[self._index % len(self.rows)])
                self._index += 1
                if self.port.write(line):
                    self.sent.append(line)
            self._read_commands()
            next_time += self.period
            delay = next_time - time.monotonic()
            if delay > 0:
                self._stop.wait(delay)
            else:
                next_time = time.monotonic()   # fell behind: no burst to catch up

    def _read_commands(self):
        self._pending += self.port.read()
        while b'\n' in self._pending:
            line, _, rest = bytes(self._pending).partition(b'\n')
            self.commands.append(line + b'\n')
            self._pending = bytearray(rest)


def build_frame_device(out_dir, sanitize: bool = False) -> Path:
    """Compile the C reference device (phri_frame.c + device_emulator.c); returns the binary.
    sanitize: with AddressSanitizer and UndefinedBehaviorSanitizer (the tests use it), so
    any out-of-bounds access or undefined behaviour in the reference aborts the device."""
    out = Path(out_dir) / 'phri_frame_device'
    sources = [FRAME_SOURCES / 'device_emulator.c', FRAME_SOURCES / 'phri_frame.c']
    checks = ['-g', '-fsanitize=address,undefined', '-fno-sanitize-recover=all'] if sanitize else []
    subprocess.run(['gcc', '-std=c99', '-O2', '-Wall', '-Wextra', '-Werror', '-pedantic', *checks,
                    '-o', str(out), *map(str, sources), '-lm'], check=True)
    return out


def start_frame_device(binary, port: PtyPort, *options) -> subprocess.Popen:
    """Run the C device on the port's master (its stdin and stdout)."""
    return subprocess.Popen([str(binary), *map(str, options)], stdin=port.master, stdout=port.master)


def run_frame_device(args) -> int:
    import tempfile
    with tempfile.TemporaryDirectory() as tmp:
        binary = build_frame_device(tmp)
        port = PtyPort(args.port)
        device = start_frame_device(binary, port, '--rate', args.rate, '--fingers', args.fingers)
        print(f'phri_frame_v1 reference device on {args.port} ({args.rate:g} frames/s); Ctrl-C to stop',
              flush=True)
        try:
            device.wait()
        except KeyboardInterrupt:
            device.terminate()
            device.wait()
        finally:
            port.close()
    return 0


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def main(argv=None):
    parser = argparse.ArgumentParser(description='A gripper device on a pseudo-terminal: the taislab_v8 '
                                     'firmware played from a bag, or the phri_frame_v1 C reference device.')
    parser.add_argument('--protocol', choices=('taislab_v8', 'phri_frame_v1'), default='taislab_v8')
    parser.add_argument('--bag', default='bags/real/interY1',
                        help='taislab_v8: the recording to play (default: %(default)s)')
    parser.add_argument('--port', default='/tmp/gripper_tty', help='path of the symlink to create')
    parser.add_argument('--rate', type=float, default=100.0, help='samples per second (V8 firmware: 100)')
    parser.add_argument('--fingers', type=int, default=4, help='phri_frame_v1: fingers per frame')
    args = parser.parse_args(argv)
    signal.signal(signal.SIGTERM, _interrupt)     # clean up the port on kill, too
    if args.protocol == 'phri_frame_v1':
        return run_frame_device(args)
    port = PtyPort(args.port)
    emulator = V8Emulator(port, v8_degrees_from_bag(args.bag), args.rate).start()
    print(f'taislab_v8 emulator on {args.port} ({args.rate:g} lines/s); Ctrl-C to stop', flush=True)
    shown = 0
    try:
        while True:
            time.sleep(0.5)
            for command in emulator.commands[shown:]:
                print('command:', command.decode(errors='replace').strip(), flush=True)
            shown = len(emulator.commands)
    except KeyboardInterrupt:
        pass
    finally:
        emulator.stop()
        port.close()
    return 0


if __name__ == '__main__':
    raise SystemExit(main())


class EnablingDevice:
    """A simulated three-position enabling device on `node`: publishes `enabling_device` at
    `rate_hz`, true while pressed (as the real switch does in its middle position), false
    while released. Starts released; the node's executor must spin."""

    def __init__(self, node, rate_hz: float = 50.0, topic: str = 'enabling_device'):
        from std_msgs.msg import Bool

        from msg_conventions.ros import contract_qos
        self.node, self.Bool = node, Bool
        self.held = False
        self.publisher = node.create_publisher(Bool, topic, contract_qos())
        self.timer = node.create_timer(1.0 / rate_hz, self.publish)

    def publish(self):
        self.publisher.publish(self.Bool(data=self.held))

    def press(self):
        self.held = True
        self.publish()

    def release(self):
        self.held = False
        self.publish()

    def close(self):
        self.node.destroy_timer(self.timer)
        self.node.destroy_publisher(self.publisher)
