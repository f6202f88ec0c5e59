"""What the view draws, as plain shapes in `gripper_link`, from numpy values. No rclpy: the
node turns each Shape into a visualization_msgs/Marker (docs/view.md).

Scales (parameters of the node, documented in docs/view.md):
- forces: `force_scale` metres of arrow per newton (0.005 m/N: 20 N is a 10 cm arrow);
- the torque about Z: an arc of radius `torque_radius` about gripper Z whose angle is
  `torque_scale` radians per N·m (3 rad/(N·m): 0.3 N·m turns 0.9 rad), counter-clockwise
  seen from +Z for a positive torque, capped just short of a full turn.

Each finger's contact force is drawn at the middle of its two pads (the kinematics place
them: c1, c2 along the phalanges, w/2 off their axes on the inner face): its normal force
(the squeeze S_i = f_n1 + f_n2) along the pads' mean inner normal, and its tangential load
T_i (a magnitude: the estimate gives it no direction) along the pad surface, toward the
fingertip. Colours say the state; `COLOURS` names them.
"""
import math
from dataclasses import dataclass, field

import numpy as np

from gripper_model.description import GripperDescription
from gripper_model.kinematics import finger_points

from .robot import finger_angles, quaternion_multiply

ARROW, LINE_STRIP, LINE_LIST, CYLINDER, SPHERE, TEXT = 'arrow', 'line_strip', 'line_list', 'cylinder', 'sphere', 'text'

COLOURS = {
    'estimate': (0.15, 0.45, 1.0, 1.0),       # the estimated wrench
    'truth': (0.6, 0.6, 0.6, 0.6),            # the simulator's (or a bag's) reference wrench
    'intent': (0.85, 0.2, 0.85, 0.9),
    'finger': (0.75, 0.75, 0.7, 1.0),         # the phalanges
    'limb': (0.95, 0.75, 0.6, 0.35),          # the estimated forearm
    'limb_truth': (0.3, 0.8, 0.3, 0.25),      # the true forearm (simulated)
    # grip state of a finger
    'fixed': (0.35, 0.6, 0.85, 1.0),          # no grip controller reporting: the fixed grasp
    'regulated': (0.2, 0.8, 0.2, 1.0),        # the grip controller regulates
    'at_bound': (1.0, 0.6, 0.0, 1.0),         # the grip is held at the comfort bound
    'slipping': (1.0, 0.1, 0.1, 1.0),         # tangential load beyond mu x normal
    'off': (0.5, 0.5, 0.5, 0.6),              # the finger does not touch
    # the compliance controller's state (its /diagnostics)
    'running': (0.2, 0.8, 0.2, 1.0),
    'stopping': (1.0, 0.6, 0.0, 1.0),
    'latched': (1.0, 0.1, 0.1, 1.0),
    'disabled': (0.5, 0.5, 0.5, 1.0),
    'unknown': (1.0, 1.0, 1.0, 1.0),
}


@dataclass(frozen=True)
class Shape:
    """One marker: `points` (K, 3) in the frame; an arrow is [tail, head], a line strip or
    list its vertices, a cylinder, sphere or text its centre (one point)."""

    ns: str
    id: int
    kind: str
    points: np.ndarray
    scale: tuple
    colour: tuple
    orientation: tuple = (0.0, 0.0, 0.0, 1.0)
    text: str = ''


@dataclass
class Inputs:
    """The latest value of each input the view draws; None where none is fresh."""

    joints: np.ndarray | None = None           # (F, 3) [θa, θ1, θ2]
    wrench: np.ndarray | None = None           # (3,) Fx, Fz [N], Tz [N·m]
    wrench_truth: np.ndarray | None = None
    contact: np.ndarray | None = None          # (3, F): normal, tangential, squeeze [N]
    intent: np.ndarray | None = None           # (2,) x, z [N]
    limb: np.ndarray | None = None             # (3,) x, z [m], yaw [rad]
    limb_truth: np.ndarray | None = None
    controller: str | None = None              # the compliance controller's state
    grip: dict = field(default_factory=dict)   # the grip controller's: enabled, at_bound (bools)


@dataclass(frozen=True)
class Scales:
    force: float = 0.005          # m / N
    torque: float = 3.0           # rad / (N·m)
    torque_radius: float = 0.06   # m
    mu: float = 0.5               # friction coefficient of the slip test (the grip controller's)
    forearm: tuple = (0.0312, 0.02496)   # semi-axes [m]: the estimator's median forearm
    forearm_length: float = 0.16  # m drawn along gripper Y


def to_gripper(points, side: int, y: float, mount) -> np.ndarray:
    """Finger-plane points (complex, from O1) -> (..., 3) in gripper_link (docs/frames.md)."""
    points = np.asarray(points)
    return np.stack([-side * (mount.finger_base_x + points.real), np.full(points.shape, y),
                     mount.finger_base_z + points.imag], -1)


def finger_geometry(description: GripperDescription, joints):
    """Per finger: the phalanges' polyline [O1, O2, tip] (F, 3, 3), the middle of its two
    pads (F, 3), their mean inner normal (F, 3) and the surface direction toward the
    fingertip (F, 3), all in gripper_link."""
    geo, mount = description.geometry, description.mount
    j = finger_angles(description, joints)
    pts = finger_points(geo, j[:, 0], j[:, 1], j[:, 2])
    tip = pts.p1 + geo.a * pts.distal_dir
    pads = np.stack([geo.c1 * pts.proximal_dir + 0.5j * geo.w * pts.proximal_dir,
                     pts.p1 + geo.c2 * pts.distal_dir + 0.5j * geo.w * pts.distal_dir], -1)
    normal = 1j * (pts.proximal_dir + pts.distal_dir)
    normal = normal / np.abs(normal)
    chains, centres, normals, along = [], [], [], []
    for f, place in enumerate(description.layout):
        def put(p):
            return to_gripper(p, place.side, place.y, mount)
        chains.append(put(np.array([0.0, pts.p1[f], tip[f]])))
        centres.append(put(pads[f].mean()))
        origin = put(0.0)
        normals.append(put(normal[f]) - origin)
        along.append(put(-1j * normal[f]) - origin)
    return np.array(chains), np.array(centres), np.array(normals), np.array(along)


def finger_states(inputs: Inputs, mu: float) -> list[str]:
    """Each finger's colour name: off, slipping, at_bound, regulated or fixed."""
    normal, tangential, squeeze = inputs.contact
    states = []
    for n, t, s in zip(normal, tangential, squeeze):
        if s <= 0.0:
            states.append('off')
        elif t > mu * n:
            states.append('slipping')
        elif inputs.grip.get('at_bound'):
            states.append('at_bound')
        elif inputs.grip.get('enabled'):
            states.append('regulated')
        else:
            states.append('fixed')
    return states


def arrow(ns: str, id_: int, tail, vector, colour, width: float = 0.006) -> Shape:
    tail = np.asarray(tail, dtype=float)
    return Shape(ns, id_, ARROW, np.array([tail, tail + vector]), (width, 2 * width, 2.5 * width), colour)


def torque_arc(ns: str, torque: float, scales: Scales, colour) -> list[Shape]:
    """The arc of `torque` about Z and an arrowhead at its end."""
    sweep = float(np.clip(torque * scales.torque, -1.9 * math.pi, 1.9 * math.pi))
    angles = np.linspace(0.0, sweep, 33)
    r = scales.torque_radius
    points = np.stack([r * np.cos(angles), r * np.sin(angles), np.zeros_like(angles)], -1)
    shapes = [Shape(ns, 0, LINE_STRIP, points, (0.004, 0.0, 0.0), colour)]
    if abs(sweep) > 1e-3:
        end = angles[-1]
        tangent = math.copysign(1.0, sweep) * np.array([-math.sin(end), math.cos(end), 0.0])
        shapes.append(arrow(ns, 1, points[-1] - 0.012 * tangent, 0.012 * tangent, colour, 0.004))
    return shapes


def forearm(ns: str, pose, scales: Scales, colour) -> Shape:
    """The forearm at (x, 0, z) turned by yaw about Z: a cylinder whose axis (its own Z)
    lies along gripper Y."""
    x, z, yaw = (float(v) for v in pose)
    # Rx(-90°) takes the cylinder's Z onto gripper Y; then the yaw about gripper Z
    turn = np.array([0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)])
    lay = np.array([-math.sin(math.pi / 4), 0.0, 0.0, math.cos(math.pi / 4)])
    q = quaternion_multiply(turn, lay)
    a, b = scales.forearm
    return Shape(ns, 0, CYLINDER, np.array([[x, 0.0, z]]), (2 * a, 2 * b, scales.forearm_length),
                 colour, tuple(float(v) for v in q))


def wrench_shapes(ns: str, wrench, scales: Scales, colour) -> list[Shape]:
    fx, fz, tz = (float(v) for v in wrench)
    return [arrow(ns, 0, (0.0, 0.0, 0.0), scales.force * np.array([fx, 0.0, fz]), colour, 0.008),
            *torque_arc(f'{ns}_torque', tz, scales, colour)]


def scene(description: GripperDescription, inputs: Inputs, scales: Scales = Scales()) -> list[Shape]:
    """Every shape of one frame of the view, from what is fresh in `inputs`."""
    shapes: list[Shape] = []
    controller = inputs.controller if inputs.controller in COLOURS else 'unknown'
    palm_z = description.mount.palm_z
    shapes.append(Shape('controller', 0, CYLINDER, np.array([[0.0, 0.0, palm_z - 0.002]]),
                        (0.09, 0.12, 0.004), COLOURS[controller]))
    if inputs.wrench is not None:
        shapes += wrench_shapes('wrench', inputs.wrench, scales, COLOURS['estimate'])
    if inputs.wrench_truth is not None:
        shapes += wrench_shapes('wrench_truth', inputs.wrench_truth, scales, COLOURS['truth'])
    if inputs.intent is not None and np.any(inputs.intent != 0):
        ix, iz = (float(v) for v in inputs.intent)
        shapes.append(arrow('intent', 0, (0.0, 0.0, 0.0), scales.force * np.array([ix, 0.0, iz]),
                            COLOURS['intent'], 0.004))
    if inputs.limb is not None:
        shapes.append(forearm('limb', inputs.limb, scales, COLOURS['limb']))
    if inputs.limb_truth is not None:
        shapes.append(forearm('limb_truth', inputs.limb_truth, scales, COLOURS['limb_truth']))
    states = None if inputs.contact is None else finger_states(inputs, scales.mu)
    if inputs.joints is not None:
        chains, centres, normals, along = finger_geometry(description, inputs.joints)
        for f, chain in enumerate(chains):
            if np.isfinite(chain).all():
                colour = COLOURS['finger'] if states is None else COLOURS[states[f]]
                shapes.append(Shape('fingers', f, LINE_STRIP, chain, (0.008, 0.0, 0.0), colour))
        if inputs.contact is not None:
            _, tangential, squeeze = inputs.contact
            for f in range(description.n_fingers):
                if not np.isfinite(centres[f]).all() or states[f] == 'off':
                    continue
                colour = COLOURS[states[f]]
                shapes.append(arrow('contact_normal', f, centres[f], scales.force * squeeze[f] * normals[f],
                                    colour, 0.004))
                shapes.append(arrow('contact_tangential', f, centres[f],
                                    scales.force * tangential[f] * along[f], colour, 0.003))
    shapes.append(Shape('status', 0, TEXT, np.array([[0.0, 0.0, -0.12]]), (0.0, 0.0, 0.012),
                        COLOURS['unknown'], text=status_text(inputs, states)))
    return shapes


def status_text(inputs: Inputs, states) -> str:
    parts = [f'controller: {inputs.controller or "unknown"}']
    if inputs.wrench is not None:
        fx, fz, tz = inputs.wrench
        parts.append(f'Fx {fx:+.1f} N  Fz {fz:+.1f} N  Tz {tz:+.2f} N·m')
    if states is not None:
        parts.append('grip: ' + ' '.join(states))
    return '\n'.join(parts)
