"""The C reference device of phri_frame_v1 on a pseudo-terminal, for the driver's tests."""
import contextlib

from phri_live.emulators import PtyPort, start_frame_device


@contextlib.contextmanager
def running_frame_device(binary, path, *options):
    """The device on a new pty at `path`; on leaving it must end cleanly: a sanitizer abort
    (AddressSanitizer / UBSan, see `build_frame_device`) shows as a non-zero exit."""
    port = PtyPort(path)
    device = start_frame_device(binary, port, *options)
    try:
        yield device
    finally:
        device.terminate()
        assert device.wait(10) == 0, 'the C device failed (sanitizer report on stderr)'
        port.close()
