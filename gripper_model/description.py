"""Gripper descriptions: YAML files loaded into validated, typed objects.

A description is named (a file shipped in share/phri_gripper/config/grippers) or given
by path. It is parsed within limits (at most 64 KiB, 8 levels deep, no YAML anchors or
aliases) and every value is checked against a physical range: lengths of a hand-sized
linkage, positive stiffnesses, angles within a turn. Every error is one line naming the file
and the key, quoting at most a short excerpt of the value.

`limits` declares the physical range of every signal the gripper delivers (each joint
angle, servo current and PWM): a sample outside it is not a measurement, and the driver and
the estimator drop and count it like a NaN (cause `out_of_range`).
"""
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from msg_conventions.names import JOINT_ROLES, joint_names
from msg_conventions.share import share_path
from msg_conventions.untrusted import UntrustedInputError, excerpt, load_yaml

MAX_DESCRIPTION_BYTES = 64 * 1024
MAX_DESCRIPTION_DEPTH = 8
LINK_LENGTH = (0.005, 0.2)      # m: a finger's links, from 5 mm to 20 cm
WIDTH = (0.001, 0.1)            # m
SPRING_LENGTH = (0.001, 0.2)    # m
STIFFNESS = (1.0, 1e5)          # N/m: from a rubber band to a stiff steel spring
LIMIT_RANGES = {'actuator': (-2 * math.pi, 2 * math.pi, 'rad'), 'proximal': (-2 * math.pi, 2 * math.pi, 'rad'),
                'distal': (-2 * math.pi, 2 * math.pi, 'rad'), 'current': (-50.0, 50.0, 'A'),
                'pwm': (-1.0, 1.0, 'duty ratio')}

FINGER_TYPES = ('compliant', 'rigid')


class DescriptionError(ValueError):
    """A gripper description that is missing, unreadable or nonsensical."""


@dataclass(frozen=True)
class Spring:
    stiffness: float                 # N/m
    rest_length: float | None        # m; None where the maker did not publish it


@dataclass(frozen=True)
class FingerGeometry:
    a: float        # proximal phalanx O1-O2 [m]
    b: float        # distal crank O2-P2 [m]
    psi: float      # crank-to-distal-phalanx angle [rad]
    e: float        # O1 to servo axis [m]
    d: float        # servo lever [m]
    gamma: float    # direction of the servo axis from O1 is -gamma [rad]
    w: float        # phalanx width [m]
    c1: float       # contact point on the proximal phalanx [m]
    c2: float       # contact point on the distal phalanx [m]
    c: float | None = None   # rigid coupler length [m] (rigid fingers only)


@dataclass(frozen=True)
class FingerPlacement:
    side: int       # +1 / -1: sign of the finger's lateral force in gripper X
    y: float        # position along gripper Y [m]


@dataclass(frozen=True)
class SignalLimits:
    """The physical range [low, high] of each signal; outside it a value is no measurement."""

    actuator: tuple[float, float]     # rad, θa
    proximal: tuple[float, float]     # rad, θ1
    distal: tuple[float, float]       # rad, θ2
    current: tuple[float, float]      # A
    pwm: tuple[float, float]          # duty ratio

    def joint_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(low, high), each (3,) in JOINT_ROLES order."""
        rows = np.array([getattr(self, role) for role in JOINT_ROLES], dtype=float)
        return rows[:, 0], rows[:, 1]

    def joints_within(self, joints, columns=(0, 1, 2)) -> np.ndarray:
        """Per sample of (..., n_fingers, 3): every joint of `columns` within its range
        (a NaN is not within: check finiteness first where it means something else)."""
        low, high = self.joint_bounds()
        columns = list(columns)
        values = np.asarray(joints, dtype=float)[..., columns]
        return ((values >= low[columns]) & (values <= high[columns])).all(axis=(-2, -1))

    def actuators_within(self, current, pwm) -> np.ndarray:
        """Per sample of (..., n_fingers) current [A] and PWM: both within their ranges."""
        current, pwm = np.asarray(current, dtype=float), np.asarray(pwm, dtype=float)
        return (((current >= self.current[0]) & (current <= self.current[1])).all(axis=-1)
                & ((pwm >= self.pwm[0]) & (pwm <= self.pwm[1])).all(axis=-1))


@dataclass(frozen=True)
class ComfortBound:
    """The most the grip may squeeze the limb (docs/grip_controller.md)."""

    max_finger_force: float          # N, one finger's normal force on the limb (both pads)
    max_grip_pwm: float              # goal PWM duty ratio the grip command may reach


@dataclass(frozen=True)
class GraspStiffness:
    """The grasp's own stiffness on the forearm, derived from the simulator's model of the
    description (gripper_driver/sim/stiffness.py); the compliance controller's stability
    envelope puts the person in series with it (docs/stability.md)."""

    lateral: float                   # N/m, along gripper X
    yaw: float                       # N m/rad, about gripper Z (0: the grasp does not hold a twist)


@dataclass(frozen=True)
class Mount:
    """Where the fingers and the flange sit in gripper_link (origin at the grasp centre)."""

    finger_base_x: float   # |x| of each proximal joint O1; a finger of side s at x = −s·this [m]
    finger_base_z: float   # z of the proximal joints [m]
    palm_z: float          # the palm's surface [m]
    flange_z: float        # the mounting flange [m], behind the palm


@dataclass(frozen=True)
class GripperDescription:
    name: str
    source: str
    finger_type: str
    n_fingers: int
    geometry: FingerGeometry
    return_spring: Spring | None
    elastic_link: Spring | None
    contact_threshold: float
    layout: tuple[FingerPlacement, ...]
    actuator: str
    measured_joints: tuple[str, ...]
    limits: SignalLimits
    mount: Mount
    comfort: ComfortBound | None = None   # None: no grip regulation for this gripper
    grasp_stiffness: GraspStiffness | None = None   # None: unknown (the person alone bounds the loop)

    @property
    def joint_names(self) -> tuple[str, ...]:
        return joint_names(self.n_fingers)


def config_dir() -> Path:
    """The installed share/phri_gripper/config, or the source tree's config/."""
    return share_path('config')


def available_grippers() -> list[str]:
    return sorted(p.stem for p in (config_dir() / 'grippers').glob('*.yaml'))


def load_description(name_or_path: str) -> GripperDescription:
    """Load a shipped description by name, or any description file by path."""
    candidate = Path(name_or_path)
    if candidate.suffix in ('.yaml', '.yml') or candidate.exists():
        path = candidate
    else:
        path = config_dir() / 'grippers' / f'{name_or_path}.yaml'
        if not path.exists():
            raise DescriptionError(
                f'unknown gripper {name_or_path!r}: not a file, and not one of '
                f'{available_grippers()} in {path.parent}')
    try:
        data = load_yaml(path, MAX_DESCRIPTION_BYTES, 'gripper description', MAX_DESCRIPTION_DEPTH)
    except UntrustedInputError as exc:
        raise DescriptionError(str(exc)) from exc
    return parse_description(data, str(path))


class _Fields:
    """Reads and checks typed values from a mapping, naming file and key on error."""

    def __init__(self, source: str, data, prefix: str = ''):
        self.source, self.prefix = source, prefix
        if not isinstance(data, dict):
            self.fail('', f'must be a mapping, got {excerpt(data)}')
        self.data = data

    def fail(self, key: str, why: str):
        where = f'{self.prefix}{key}' if key else (self.prefix.rstrip('.') or '<top level>')
        raise DescriptionError(f"{self.source}: key '{where}': {why}")

    def raw(self, key: str, optional: bool = False):
        if key not in self.data:
            if optional:
                return None
            self.fail(key, 'missing')
        return self.data[key]

    def sub(self, key: str, optional: bool = False):
        value = self.raw(key, optional)
        return None if value is None else _Fields(self.source, value, f'{self.prefix}{key}.')

    def number(self, key: str, low=-math.inf, high=math.inf, optional=False, unit=''):
        value = self.raw(key, optional)
        if value is None:
            if optional:
                return None
            self.fail(key, 'must be a number, got null')
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(key, f'must be a number, got {excerpt(value)}')
        value = float(value)
        if not math.isfinite(value) or not low <= value <= high:
            self.fail(key, f'must be in [{low}, {high}] {unit}, got {value}'.rstrip())
        return value

    def length(self, key: str, optional: bool = False, bounds=LINK_LENGTH):
        value = self.number(key, optional=optional)
        if value is not None and not bounds[0] <= value <= bounds[1]:
            self.fail(key, f'must be a length in [{bounds[0]}, {bounds[1]}] m, got {value}')
        return value

    def interval(self, key: str, low: float, high: float, unit: str) -> tuple[float, float]:
        value = self.raw(key)
        if (not isinstance(value, list) or len(value) != 2
                or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value)):
            self.fail(key, f'must be [low, high] in {unit}, got {excerpt(value)}')
        lo, hi = float(value[0]), float(value[1])
        if not (math.isfinite(lo) and math.isfinite(hi) and low <= lo < hi <= high):
            self.fail(key, f'must be [low, high] with {low:g} <= low < high <= {high:g} {unit}, '
                      f'got {excerpt(value)}')
        return lo, hi

    def text(self, key: str, choices=None):
        value = self.raw(key)
        if not isinstance(value, str) or not value:
            self.fail(key, f'must be a non-empty string, got {excerpt(value)}')
        if choices is not None and value not in choices:
            self.fail(key, f'must be one of {list(choices)}, got {excerpt(value)}')
        return value


def _spring(fields: _Fields | None) -> Spring | None:
    if fields is None:
        return None
    stiffness = fields.number('stiffness', *STIFFNESS, unit='N/m')
    return Spring(stiffness, fields.length('rest_length', optional=True, bounds=SPRING_LENGTH))


def parse_description(data, source: str) -> GripperDescription:
    top = _Fields(source, data)
    finger_type = top.text('finger_type', FINGER_TYPES)
    n_fingers = top.number('fingers', 1, 8)
    if n_fingers != int(n_fingers):
        top.fail('fingers', f'must be a whole number, got {n_fingers}')
    n_fingers = int(n_fingers)

    geo = top.sub('geometry')
    geometry = FingerGeometry(
        a=geo.length('a'), b=geo.length('b'),
        psi=geo.number('psi', 0.0, math.pi, unit='rad'),
        e=geo.length('e'), d=geo.length('d'),
        gamma=geo.number('gamma', -math.pi, math.pi, unit='rad'),
        w=geo.length('w', bounds=WIDTH), c1=geo.length('c1'), c2=geo.length('c2'),
        c=geo.length('c', optional=(finger_type == 'compliant')),
    )
    if geometry.c1 > geometry.a:
        geo.fail('c1', f'contact point {geometry.c1} m lies beyond the phalanx (a = {geometry.a} m)')
    reach = geometry.e + geometry.d + geometry.a + geometry.b
    if geometry.c is not None and geometry.c >= reach:
        geo.fail('c', f'a coupler of {geometry.c} m cannot close the loop (at most e + d + a + b = {reach:.4f} m)')

    return_spring = _spring(top.sub('return_spring', optional=True))
    elastic_link = _spring(top.sub('elastic_link', optional=(finger_type == 'rigid')))
    if finger_type == 'compliant':
        for key, spring in (('return_spring', return_spring), ('elastic_link', elastic_link)):
            if spring is None or spring.rest_length is None:
                top.fail(f'{key}.rest_length', 'a compliant finger needs both springs in full')

    layout_raw = top.raw('layout')
    if not isinstance(layout_raw, list) or len(layout_raw) != n_fingers:
        top.fail('layout', f'must list one placement per finger ({n_fingers}), got {excerpt(layout_raw)}')
    layout = []
    for i, item in enumerate(layout_raw):
        place = _Fields(source, item, f'layout[{i}].')
        side = place.number('side', -1, 1)
        if side not in (-1.0, 1.0):
            place.fail('side', f'must be +1 or -1, got {side}')
        layout.append(FingerPlacement(int(side), place.number('y', -0.5, 0.5, unit='m')))

    measured = top.raw('measured_joints')
    if (not isinstance(measured, list) or not measured
            or any(role not in JOINT_ROLES for role in measured)):
        top.fail('measured_joints', f'must be a list drawn from {list(JOINT_ROLES)}, got {excerpt(measured)}')

    ranges = top.sub('limits')
    limits = SignalLimits(**{key: ranges.interval(key, low, high, unit)
                             for key, (low, high, unit) in LIMIT_RANGES.items()})
    contact_threshold = top.number('contact_threshold', 0.0, math.pi / 2, unit='rad')
    if not limits.distal[0] <= contact_threshold <= limits.distal[1]:
        top.fail('contact_threshold', f'{contact_threshold} rad lies outside the distal joint\'s range {limits.distal}')

    comfort = top.sub('comfort', optional=True)
    if comfort is not None:
        comfort = ComfortBound(comfort.number('max_finger_force', 0.0, 100.0, unit='N'),
                               comfort.number('max_grip_pwm', 0.0, 1.0))

    grasp = top.sub('grasp_stiffness', optional=True)
    if grasp is not None:
        grasp = GraspStiffness(grasp.number('lateral', *STIFFNESS, unit='N/m'),
                               grasp.number('yaw', 0.0, 1e3, unit='N m/rad'))

    mount_fields = top.sub('mount')
    mount = Mount(*(mount_fields.number(key, -1.0, 1.0, unit='m') for key in
                    ('finger_base_x', 'finger_base_z', 'palm_z', 'flange_z')))
    if not mount.flange_z < mount.finger_base_z <= mount.palm_z < 0.0:
        mount_fields.fail('flange_z', 'must lie behind the finger joints, and those at or behind '
                          f'the palm, behind the grasp centre: got {mount}')
    if mount.finger_base_x <= 0.0:
        mount_fields.fail('finger_base_x', f'must be positive, got {mount.finger_base_x}')

    return GripperDescription(
        name=top.text('name'),
        source=source,
        finger_type=finger_type,
        n_fingers=n_fingers,
        geometry=geometry,
        return_spring=return_spring,
        elastic_link=elastic_link,
        contact_threshold=contact_threshold,
        layout=tuple(layout),
        actuator=top.text('actuator'),
        measured_joints=tuple(measured),
        limits=limits,
        comfort=comfort,
        grasp_stiffness=grasp,
        mount=mount,
    )
