"""Analytical interaction wrench of the compliant gripper (Ruiz-Ruiz et al., Machines 2022).

Per finger (eqs. 1-7): the spring lengths h (return spring S1, O1-P2) and c (elastic link
S2, P3-P2), their forces f = k (l_rest − l) (eq. 3), the actuator torque the elastic link
transmits τa = d f_S2 cos α (eqs. 4-5), and the normal contact forces at both phalanges
by virtual work (eqs. 6-7). With the phalanx angles q = (θ1, θ2) as generalised
coordinates, the springs act at P2 with generalised force Q = (P2 × F, (P2 − P1) × F),
and normal contact forces f_n1 at c1 and f_n2 at c2 enter through

    J_nᵀ = | c1   a cos θ2 + c2 |      so   f_n2 = Q2 / c2,
           | 0    c2            |           f_n1 = (Q1 − (a cos θ2 + c2) f_n2) / c1.

The return spring enters with the sign of the authors' estimator: it pushes P2 away from
O1 with k1 (h − l1). Read the other way (a tension spring pulling P2 in), the estimate's
RMSE on the recorded torque bags is up to 37 % worse: see docs/model.md.

All fingers (eqs. 8-10, with the layout of the gripper description): each phalanx pushes
the limb with f_n along its inner normal; its x component enters Fx with the finger's
`side`; Fz is the authors' sum of the proximal phalanges' z components minus the distal
ones', negated: the authors' Z points into the palm, the contract's out of it (REP 103,
docs/frames.md), so +Fz is a pull out of the grasp; Tz = −Σ y_i Fx_i, the moment about Z
of each finger's lateral force at its position y_i along the forearm.

A finger out of contact (θ2 < contact_threshold) contributes nothing.
"""
from dataclasses import dataclass

import numpy as np

from gripper_model.description import DescriptionError, GripperDescription
from gripper_model.kinematics import cross, finger_points, servo_axis


@dataclass(frozen=True)
class FingerStatics:
    """Per-finger quantities, arrays of shape (..., n_fingers)."""

    return_spring_length: np.ndarray    # h [m]
    elastic_link_length: np.ndarray     # c [m]
    return_spring_force: np.ndarray     # f_S1 = k1 (l1 − h) [N]
    elastic_link_force: np.ndarray      # f_S2 = k2 (l2 − c) [N], > 0 when compressed
    actuator_torque: np.ndarray         # τa [N·m]
    proximal_force: np.ndarray          # f_n1 [N], > 0 pushing the limb
    distal_force: np.ndarray            # f_n2 [N]
    proximal_normal: np.ndarray         # unit inner normals, complex, finger frame
    distal_normal: np.ndarray
    in_contact: np.ndarray              # bool


class AnalyticalModel:
    """The kinetostatic model of one gripper description. Stateless and vectorised.

    Inputs are joint arrays of shape (..., n_fingers, 3) with columns [θa, θ1, θ2]; a
    single sample is simply shape (n_fingers, 3) and gives the same numbers as the same
    sample inside a batch.
    """

    def __init__(self, description: GripperDescription):
        if description.finger_type != 'compliant':
            raise DescriptionError(
                f'{description.source}: gripper {description.name!r} has {description.finger_type} '
                'fingers without an elastic link; the analytical model needs one '
                '(use a learned method for this gripper)')
        self.description = description
        self.geometry = description.geometry
        self.side = np.array([p.side for p in description.layout], dtype=float)
        self.y = np.array([p.y for p in description.layout], dtype=float)

    def _contact_forces(self, joints):
        """Kinematics, spring forces and normal contact forces: the shared first half."""
        geo, s1, s2 = self.geometry, self.description.return_spring, self.description.elastic_link
        joints = np.asarray(joints, dtype=float)
        theta_2 = joints[..., 2]
        pts = finger_points(geo, joints[..., 0], joints[..., 1], theta_2)
        h = np.abs(pts.p2)
        link = pts.p2 - pts.p3
        c = np.abs(link)
        link_dir = link / c
        f_s1 = s1.stiffness * (s1.rest_length - h)
        f_s2 = s2.stiffness * (s2.rest_length - c)
        # Spring forces on P2: S2 pushes along P3->P2 when compressed; S1 as the authors'.
        spring_force = f_s2 * link_dir - f_s1 * pts.p2 / h
        q1 = cross(pts.p2, spring_force)
        q2 = cross(pts.p2 - pts.p1, spring_force)
        f_n2 = q2 / geo.c2
        f_n1 = (q1 - (geo.a * np.cos(theta_2) + geo.c2) * f_n2) / geo.c1
        in_contact = theta_2 >= self.description.contact_threshold
        return pts, h, c, link_dir, f_s1, f_s2, f_n1, f_n2, in_contact

    def finger_statics(self, joints) -> FingerStatics:
        pts, h, c, link_dir, f_s1, f_s2, f_n1, f_n2, in_contact = self._contact_forces(joints)
        return FingerStatics(
            return_spring_length=h, elastic_link_length=c,
            return_spring_force=f_s1, elastic_link_force=f_s2,
            actuator_torque=cross(pts.p3 - servo_axis(self.geometry), f_s2 * link_dir),
            proximal_force=f_n1, distal_force=f_n2,
            proximal_normal=1j * pts.proximal_dir, distal_normal=1j * pts.distal_dir,
            in_contact=in_contact,
        )

    def finger_forces(self, joints):
        """Per finger, its lateral force in gripper X and its z force along gripper Z (the
        authors' proximal minus distal, with the sign of the contract's Z), each
        (..., n_fingers): the terms eqs. 8-10 sum."""
        pts, _, _, _, _, _, f_n1, f_n2, in_contact = self._contact_forces(joints)
        # Each phalanx pushes the limb along its inner normal i * direction.
        proximal = np.where(in_contact, f_n1, 0.0) * (1j * pts.proximal_dir)
        distal = np.where(in_contact, f_n2, 0.0) * (1j * pts.distal_dir)
        return self.side * (proximal.real + distal.real), distal.imag - proximal.imag

    def wrench_from_finger_forces(self, finger_fx, finger_fz) -> np.ndarray:
        out = np.empty(finger_fx.shape[:-1] + (3,))
        out[..., 0] = finger_fx.sum(axis=-1)
        out[..., 1] = finger_fz.sum(axis=-1)
        out[..., 2] = -(finger_fx * self.y).sum(axis=-1)
        return out

    def wrench(self, joints) -> np.ndarray:
        """Interaction wrench [Fx, Fz, Tz] of shape (..., 3) for joints (..., n_fingers, 3)."""
        return self.wrench_from_finger_forces(*self.finger_forces(joints))

    def wrench_and_finger_forces(self, joints) -> np.ndarray:
        """[Fx, Fz, Tz, fx_1..n, fz_1..n] (..., 3 + 2 n): the hybrid's analytical features."""
        finger_fx, finger_fz = self.finger_forces(joints)
        return np.concatenate([self.wrench_from_finger_forces(finger_fx, finger_fz),
                               finger_fx, finger_fz], axis=-1)
