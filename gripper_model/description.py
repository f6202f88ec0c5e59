"""Gripper descriptions: YAML files loaded into validated, typed objects.

A description is named (a file shipped in share/phri_gripper/config/grippers) or given
by path. Every error names the file and the key.
"""
import math
from dataclasses import dataclass
from pathlib import Path

import yaml

from msg_conventions.names import JOINT_ROLES, joint_names
from msg_conventions.share import share_path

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
        data = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise DescriptionError(f'{path}: cannot read: {exc}') from exc
    except yaml.YAMLError as exc:
        raise DescriptionError(f'{path}: not valid YAML: {exc}') from exc
    return parse_description(data, str(path))


class _Fields:
    """Reads and checks typed values from a mapping, naming file and key on error."""

    def __init__(self, source: str, data, prefix: str = ''):
        self.source, self.prefix = source, prefix
        if not isinstance(data, dict):
            self.fail('', f'must be a mapping, got {type(data).__name__}')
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
            self.fail(key, f'must be a number, got {value!r}')
        value = float(value)
        if not math.isfinite(value) or not low <= value <= high:
            self.fail(key, f'must be in [{low}, {high}] {unit}, got {value}'.rstrip())
        return value

    def length(self, key: str, optional: bool = False):
        value = self.number(key, optional=optional)
        if value is not None and not 0.0 < value <= 1.0:
            self.fail(key, f'must be a positive length in m (at most 1 m), got {value}')
        return value

    def text(self, key: str, choices=None):
        value = self.raw(key)
        if not isinstance(value, str) or not value:
            self.fail(key, f'must be a non-empty string, got {value!r}')
        if choices is not None and value not in choices:
            self.fail(key, f'must be one of {list(choices)}, got {value!r}')
        return value


def _spring(fields: _Fields | None) -> Spring | None:
    if fields is None:
        return None
    stiffness = fields.number('stiffness', 0.0, 1e6, unit='N/m')
    if stiffness <= 0.0:
        fields.fail('stiffness', f'must be positive, got {stiffness}')
    return Spring(stiffness, fields.length('rest_length', optional=True))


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
        w=geo.length('w'), c1=geo.length('c1'), c2=geo.length('c2'),
        c=geo.length('c', optional=(finger_type == 'compliant')),
    )
    if geometry.c1 > geometry.a:
        geo.fail('c1', f'contact point {geometry.c1} m lies beyond the phalanx (a = {geometry.a} m)')

    return_spring = _spring(top.sub('return_spring', optional=True))
    elastic_link = _spring(top.sub('elastic_link', optional=(finger_type == 'rigid')))
    if finger_type == 'compliant':
        for key, spring in (('return_spring', return_spring), ('elastic_link', elastic_link)):
            if spring is None or spring.rest_length is None:
                top.fail(f'{key}.rest_length', 'a compliant finger needs both springs in full')

    layout_raw = top.raw('layout')
    if not isinstance(layout_raw, list) or len(layout_raw) != n_fingers:
        top.fail('layout', f'must list one placement per finger ({n_fingers}), got {layout_raw!r}')
    layout = []
    for i, item in enumerate(layout_raw):
        place = _Fields(source, item, f'layout[{i}].')
        side = place.number('side', -1, 1)
        if side not in (-1.0, 1.0):
            place.fail('side', f'must be +1 or -1, got {side}')
        layout.append(FingerPlacement(int(side), place.number('y', -1.0, 1.0, unit='m')))

    measured = top.raw('measured_joints')
    if (not isinstance(measured, list) or not measured
            or any(role not in JOINT_ROLES for role in measured)):
        top.fail('measured_joints', f'must be a list drawn from {list(JOINT_ROLES)}, got {measured!r}')

    return GripperDescription(
        name=top.text('name'),
        source=source,
        finger_type=finger_type,
        n_fingers=n_fingers,
        geometry=geometry,
        return_spring=return_spring,
        elastic_link=elastic_link,
        contact_threshold=top.number('contact_threshold', 0.0, math.pi / 2, unit='rad'),
        layout=tuple(layout),
        actuator=top.text('actuator'),
        measured_joints=tuple(measured),
    )
