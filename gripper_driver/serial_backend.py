"""backend:=serial: a wire protocol over a SerialLink, behind the node's backend interface."""
import math

from msg_conventions.params import load_spec

from .backend import ERROR, OK, WARN, BackendError, GraspCommand
from .link import CONNECTED, SerialLink
from .protocols import ProtocolError, make_protocol
from .protocols.framed import HEARTBEAT_TIMEOUT

MAX_BAUD = int(load_spec('gripper_driver')['baud'].bounds[1])   # the `baud` parameter's upper bound


def check_baud(protocol, baud: int) -> int:
    """The baud rate to open the port at (0: the protocol's), or BackendError: too slow to
    carry the protocol's samples (its stamps would lag by minutes) or beyond any port."""
    baud = baud or protocol.default_baud
    least = math.ceil(protocol.sample_bytes * 10 / protocol.nominal_period)   # 10 bits a byte
    if not least <= baud <= MAX_BAUD:
        raise BackendError(f'baud {baud}: {protocol.name} sends a sample of up to {protocol.sample_bytes} '
                           f'bytes every {protocol.nominal_period * 1000:g} ms, which needs at least '
                           f'{least} baud; a serial port takes at most {MAX_BAUD}')
    return baud


class SerialBackend:

    def __init__(self, protocol_name: str, n_fingers: int, port: str, baud: int,
                 grasp: GraspCommand, logger=None, now_ns=None, heartbeat_timeout: float = HEARTBEAT_TIMEOUT,
                 limits=None, **link_options):
        self.grasp = grasp
        try:
            self.protocol = make_protocol(protocol_name, n_fingers, heartbeat_timeout, limits)
            # encode both commands once now, so a bad configuration fails at start-up
            self._command(True)
            self._command(False)
        except ProtocolError as exc:
            raise BackendError(str(exc)) from exc
        self.logger = logger
        self.port = port
        self.baud = check_baud(self.protocol, baud)
        self._link_options = dict(link_options, **({'now_ns': now_ns} if now_ns else {}))
        self.link: SerialLink | None = None
        self._faults_reported = 0
        self._went_back_reported = 0

    def _command(self, close: bool) -> tuple[bytes, str]:
        grasp = self.grasp
        if not close:
            return self.protocol.open(grasp.open_pwm), f'open with a PWM duty of {grasp.open_pwm:g}'
        if grasp.close_mode == 'current':
            return (self.protocol.close_current(grasp.close_current),
                    f'close with a current limit of {grasp.close_current:g} A')
        return self.protocol.close_pwm(grasp.close_pwm), f'close with a goal PWM duty of {grasp.close_pwm:g}'

    def start(self, on_sample):
        self.link = SerialLink(self.port, self.baud, self.protocol, on_sample, logger=self.logger,
                               **self._link_options)
        self.link.start()

    def relax(self):
        if self.link is None or not self.link.write(self.protocol.relax()):
            raise BackendError(self.link.last_error if self.link else 'backend not started')

    def stop(self):
        if self.link is None:
            return
        if not self.link.stop(final=self.protocol.relax()) and self.logger is not None:
            self.logger.warning(f'could not relax the servos at shutdown: {self.link.last_error}')
        self.link = None

    def grip(self, close: bool) -> str:
        command, what = self._command(close)
        self._write(command)
        return f'sent: {what}'

    def set_grip(self, duty) -> str:
        """A grip command: closing goal PWM duty per finger (the protocol's CLOSE_PWM)."""
        try:
            command = self.protocol.close_pwm(duty)
        except ProtocolError as exc:
            raise BackendError(str(exc)) from exc
        self._write(command)
        return 'sent: grip'

    def _write(self, command: bytes):
        if self.link is None or not self.link.write(command):
            raise BackendError(self.link.last_error if self.link else 'backend not started')

    def diagnostics(self):
        link = self.link
        if link is None:
            return ERROR, 'not started', {}
        parser = link.parser
        values = {
            'link_state': link.state, 'port': self.port, 'baud': self.baud,
            'protocol': self.protocol.name, 'samples_decoded': link.samples,
            'bytes_received': link.bytes_received, 'connects': link.connects,
            'link_losses': link.losses, 'device_status': self.protocol.describe_status(
                getattr(parser, 'last_status', None)),
            'device_ack_seq': getattr(parser, 'last_ack_seq', None),
            'last_error': max((link.last_error_time, link.last_error),
                              (parser.drops.last_error_time, parser.drops.last_error))[1],
            'consumer_errors': link.callback_errors,
            'last_link_error': link.last_error, 'last_parse_error': parser.drops.last_error,
        }
        values.update({f'dropped_{cause}': n for cause, n in sorted(dict(parser.dropped).items())})
        values['stamps_clamped'] = link.stamps.clamped
        if link.state != CONNECTED:
            return ERROR, f'link {link.state}: {link.last_error}', values
        went_back, self._went_back_reported = (link.stamps.clock_went_back - self._went_back_reported,
                                               link.stamps.clock_went_back)
        if went_back:
            self._faults_reported = parser.drops.faults
            return ERROR, (f'the clock went back: {went_back} samples not published since the last '
                           'report (their stamps would have to be invented)'), values
        faults, self._faults_reported = parser.drops.faults - self._faults_reported, parser.drops.faults
        if faults:
            return WARN, f'connected; {faults} corrupt or lost samples since the last report', values
        return OK, 'connected', values


def serial_backend(description, param: dict, grasp: GraspCommand, logger, now_ns) -> SerialBackend:
    """The serial backend from the node's parameter values."""
    return SerialBackend(
        param['protocol'], description.n_fingers, param['port'], param['baud'], grasp,
        logger=logger, now_ns=now_ns, heartbeat_timeout=param['heartbeat_timeout'], limits=description.limits,
        reconnect_period=param['reconnect_period'], silence_timeout=param['silence_timeout'])
