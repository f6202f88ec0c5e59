"""The reference wrench of a recording, from whichever sensor measured it, in gripper_link.

A calibration recording has the gripper's joints and a reference: an F/T sensor under the
gripper, the arm's external-wrench estimate, a force plate. Each publishes a WrenchStamped
in its own frame, at its own rate. `Reference` says where to find it and how the sensor's
frame sits in `gripper_link` (a fixed rotation and offset); `reference_at_samples` reads
it, moves it into `gripper_link` and resamples it onto the joint samples' stamps:

- rotation R (sensor axes in gripper_link) and offset p (the sensor's origin in
  gripper_link, m): f = R f_s and τ = R τ_s + p × f, the moment about gripper_link's origin;
- `reaction`: the sensor reports the wrench the gripper exerts on it (most F/T sensors
  under a tool), so the person's wrench on the gripper is its negative;
- linear interpolation in time; a joint sample outside the reference's span, or between two
  reference samples further apart than `max_gap` (default three of its median periods),
  gets no reference (NaN: training and evaluation leave it out).
"""
from dataclasses import dataclass

import numpy as np

from msg_conventions import names

from .bagio import WRENCH_TYPE, BagError, header_stamp_ns, read_topics


@dataclass(frozen=True)
class Reference:
    topic: str = names.bag_topic(names.GROUND_TRUTH_WRENCH)
    rpy_deg: tuple = (0.0, 0.0, 0.0)      # roll, pitch, yaw of the sensor frame in gripper_link
    offset_m: tuple = (0.0, 0.0, 0.0)     # the sensor frame's origin in gripper_link
    reaction: bool = False
    max_gap_s: float | None = None
    mount_given: bool = False             # the user stated the mount (even an identity one)

    @property
    def identity(self) -> bool:
        return not any(self.rpy_deg) and not any(self.offset_m) and not self.reaction

    def rotation(self) -> np.ndarray:
        return rotation_from_rpy(*np.radians(self.rpy_deg))

    def describe_mount(self) -> str:
        if self.identity:
            return 'as recorded'
        parts = []
        if any(self.rpy_deg):
            parts.append('rotated by roll/pitch/yaw ' + ', '.join(f'{a:g}' for a in self.rpy_deg) + ' deg')
        if any(self.offset_m):
            parts.append('offset ' + ', '.join(f'{v:g}' for v in self.offset_m) + ' m')
        if self.reaction:
            parts.append('negated (the sensor reports the reaction)')
        return ', '.join(parts)


def rotation_from_rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll) (REP 103 fixed-axis roll, pitch, yaw)."""
    cr, sr, cp, sp, cy, sy = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def to_gripper_frame(wrench6: np.ndarray, reference: Reference) -> np.ndarray:
    """(m, 6) [fx, fy, fz, τx, τy, τz] in the sensor frame -> the same in gripper_link."""
    R = reference.rotation()
    force = wrench6[:, :3] @ R.T
    torque = wrench6[:, 3:] @ R.T + np.cross(np.asarray(reference.offset_m, dtype=float), force)
    out = np.hstack([force, torque])
    return -out if reference.reaction else out


def resample(src_ns: np.ndarray, values: np.ndarray, dst_ns: np.ndarray, max_gap_ns: float) -> np.ndarray:
    """`values` (m, k) at `src_ns`, linearly interpolated at `dst_ns`; NaN outside the span
    and across gaps wider than `max_gap_ns`."""
    order = np.argsort(src_ns, kind='stable')
    src, values = src_ns[order], values[order]
    out = np.full((len(dst_ns), values.shape[1]), np.nan)
    if len(src) == 0:
        return out
    right = np.searchsorted(src, dst_ns, side='left')
    exact = (right < len(src)) & (src[np.minimum(right, len(src) - 1)] == dst_ns)
    out[exact] = values[right[exact]]
    inside = ~exact & (right > 0) & (right < len(src))
    lo, hi = right[inside] - 1, right[inside]
    gap = (src[hi] - src[lo]).astype(float)
    ok = gap <= max_gap_ns
    w = ((dst_ns[inside] - src[lo]) / np.where(gap > 0, gap, 1.0))[:, None]
    blended = values[lo] + w * (values[hi] - values[lo])
    rows = np.flatnonzero(inside)
    out[rows[ok]] = blended[ok]
    return out


@dataclass
class ReferenceReport:
    topic: str
    frame_id: str
    messages: int
    rate_hz: float
    mount: str
    samples: int
    covered: int

    def line(self) -> str:
        missing = self.samples - self.covered
        return (f'reference {self.topic} (frame {self.frame_id or "none"}, {self.messages} messages at '
                f'{self.rate_hz:.0f} Hz), {self.mount}, into {names.DEFAULT_FRAME}; resampled onto '
                f'{self.covered} of {self.samples} joint samples'
                + (f' ({missing} outside its span or across its gaps: left out)' if missing else ''))


def reference_at_samples(path, stamps_ns: np.ndarray, reference: Reference
                         ) -> tuple[np.ndarray, ReferenceReport]:
    """((n, 3) [force x, force z, torque z] in gripper_link at the joint stamps, report)."""
    topics, rows = read_topics(path, lambda topic, msgtype: topic == reference.topic)
    if reference.topic not in topics:
        wrenches = sorted(t for t, m in topics.items() if m == WRENCH_TYPE)
        raise BagError(f'{path}: no reference topic {reference.topic} (its WrenchStamped topics: '
                       f'{", ".join(wrenches) or "none"}; choose one with --truth-topic)')
    if topics[reference.topic] != WRENCH_TYPE:
        raise BagError(f'{path}: {reference.topic} is a {topics[reference.topic]}, not a {WRENCH_TYPE}')
    messages = [m for _, m in rows[reference.topic]]
    if len(messages) < 2:
        raise BagError(f'{path}: {reference.topic} holds {len(messages)} message(s): too few to resample')
    frames = sorted({m.header.frame_id for m in messages})
    if len(frames) > 1:
        raise BagError(f'{path}: {reference.topic} changes frame ({", ".join(frames)}); one fixed mount only')
    frame = frames[0]
    if frame not in ('', names.DEFAULT_FRAME) and not reference.mount_given:
        raise BagError(f'{path}: {reference.topic} is in frame {frame}, not {names.DEFAULT_FRAME}: give '
                       f'its mount with --truth-rpy and --truth-offset (--truth-rpy 0,0,0 if it '
                       f'is aligned)')
    stamps = np.array([header_stamp_ns(m) for m in messages], dtype=np.int64)
    wrench6 = np.array([(m.wrench.force.x, m.wrench.force.y, m.wrench.force.z,
                         m.wrench.torque.x, m.wrench.torque.y, m.wrench.torque.z) for m in messages])
    in_gripper = to_gripper_frame(wrench6, reference)[:, [0, 2, 5]]
    periods = np.diff(np.sort(stamps))
    period = float(np.median(periods[periods > 0])) if (periods > 0).any() else 0.0
    max_gap = reference.max_gap_s * 1e9 if reference.max_gap_s else 3.0 * period
    truth = resample(stamps, in_gripper, stamps_ns, max_gap)
    covered = int(np.isfinite(truth).all(axis=1).sum())
    report = ReferenceReport(reference.topic, frame, len(messages), 1e9 / period if period else 0.0,
                             reference.describe_mount(), len(stamps_ns), covered)
    return truth, report


# ---------------------------------------------------------------- the command-line options
def _triple(text: str, option: str) -> tuple:
    try:
        values = tuple(float(v) for v in text.split(','))
    except ValueError:
        values = ()
    if len(values) != 3 or not all(np.isfinite(values)):
        raise BagError(f'{option} {text!r}: expected three numbers, e.g. 0,0,90')
    return values


def add_reference_options(parser):
    """`phri train` and `phri evaluate`: where the reference wrench is and how it is mounted."""
    parser.add_argument('--truth-topic', default=Reference.topic, metavar='TOPIC',
                        help='the reference WrenchStamped, from any sensor (default: %(default)s)')
    parser.add_argument('--truth-rpy', default=None, metavar='R,P,Y',
                        help='roll, pitch, yaw [deg] of the reference\'s frame in gripper_link '
                             '(default: aligned; required when its frame is not gripper_link)')
    parser.add_argument('--truth-offset', default=None, metavar='X,Y,Z',
                        help='the reference frame\'s origin in gripper_link [m] (default: 0,0,0)')
    parser.add_argument('--truth-reaction', action='store_true',
                        help='the sensor reports the wrench the gripper exerts on it: negate it')
    parser.add_argument('--truth-max-gap', type=float, default=None, metavar='S',
                        help='no reference across gaps longer than S seconds (default: three of '
                             'its median sample periods)')


def reference_from_args(args) -> Reference:
    if args.truth_max_gap is not None and not args.truth_max_gap > 0:
        raise BagError('--truth-max-gap must be positive')
    return Reference(
        topic=args.truth_topic,
        rpy_deg=_triple(args.truth_rpy, '--truth-rpy') if args.truth_rpy else (0.0, 0.0, 0.0),
        offset_m=_triple(args.truth_offset, '--truth-offset') if args.truth_offset else (0.0, 0.0, 0.0),
        reaction=args.truth_reaction, max_gap_s=args.truth_max_gap,
        mount_given=args.truth_rpy is not None or args.truth_offset is not None)
