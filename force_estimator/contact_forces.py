"""Per-finger contact forces for grip control (the estimator's `contact_forces` topic).
Pure numpy, no rclpy.

The analytical model (docs/model.md) gives each finger's pad forces f_n1, f_n2 along
the phalanges' inner normals; their sum is the finger's push on the limb, v_i, in the
gripper's X-Z plane. At grasp (the first `reference_window` samples in contact, again
after `rereference`, which the estimator's tare calls) v_i points along the finger's
squeeze direction g_i, and from then on, per finger:

    squeeze     S_i = f_n1 + f_n2                        the finger's grip on the limb
    normal      N_i = min(f_n1, f_n2)                    its lighter-loaded pad
    tangential  T_i = |Δv_i − (Δv_i·g_i) g_i| + max(−Δv_i·g_i, 0),   Δv_i = v_i − v_i(grasp)

T_i is the load across the squeeze plus any squeeze lost to it: what a person pulling
or pushing the limb out of its rest grasp adds. A tighter grip (v_i growing along g_i)
raises S_i and N_i and leaves T_i alone, so a grip controller does not read its own
squeeze as load. The ratio μ N_i / T_i is the friction cone of eq. 1 of the grip-control
paper for the finger's weaker pad carrying the finger's whole load: conservative, as the
paper's μ = 0.5 is. The model's pads are frictionless, so T_i is the load as the joints
see it (the joints hardly feel a pad's shear: its moment arm about a joint is half a
phalanx width), not a measured shear. A finger out of contact has zeros.

With an output filter (the estimator's `filter`, filters.py), every finger's three
quantities are filtered, each with its own noises, and a finger out of contact still reads
zeros; a new grasp reference (`rereference`) starts the filter again, for T_i changes its
reference there.

`ContactForces.batch` over a recording and `ContactForces.step` one sample at a time
give the same numbers.
"""
import numpy as np

from .analytical import AnalyticalModel
from .filters import NoFilter

QUANTITIES = ('normal', 'tangential', 'squeeze')


class ContactForces:
    """Normal, tangential force and squeeze per finger [N], from the joints of one gripper."""

    def __init__(self, model: AnalyticalModel, reference_window: int = 10, output_filter=None):
        if int(reference_window) < 1:
            raise ValueError(f'reference_window must be at least 1 sample, got {reference_window}')
        self.model = model
        self.filter = output_filter or NoFilter()
        self.window = int(reference_window)
        self.n = model.description.n_fingers
        self.rereference()

    def rereference(self):
        """The next `reference_window` samples in contact are the grasp again."""
        self._sum = np.zeros((self.n, 2))
        self._count = np.zeros(self.n, dtype=int)
        self.filter.reset()

    def _pads(self, joints):
        """Pad forces (..., F, 2) and each finger's push v (..., F, 2) [x, z], gripper frame."""
        st = self.model.finger_statics(joints)
        f1 = np.where(st.in_contact, st.proximal_force, 0.0)
        f2 = np.where(st.in_contact, st.distal_force, 0.0)
        push = f1 * st.proximal_normal + f2 * st.distal_normal
        return np.stack([f1, f2], -1), np.stack([-self.model.side * push.real, push.imag], -1), st.in_contact

    @staticmethod
    def _split(pads, push, reference_sum, reference_count, touching):
        reference = reference_sum / np.maximum(reference_count, 1)[..., None]
        length = np.linalg.norm(reference, axis=-1, keepdims=True)
        direction = np.where(length > 0, reference / np.where(length > 0, length, 1.0), 0.0)
        change = push - reference
        along = (change * direction).sum(-1)
        across = np.linalg.norm(change - along[..., None] * direction, axis=-1)
        tangential = across + np.maximum(-along, 0.0)
        normal = np.maximum(pads.min(-1), 0.0)
        squeeze = np.maximum(pads.sum(-1), 0.0)
        return tuple(np.where(touching, v, 0.0) for v in (normal, tangential, squeeze))

    def step(self, joints, stamp_ns=None):
        """(normal, tangential, squeeze), each (F,) [N], of one (F, 3) sample taken at
        `stamp_ns` (which a filter needs)."""
        pads, push, touching = self._pads(np.asarray(joints, dtype=float))
        learning = touching & (self._count < self.window)
        self._sum[learning] += push[learning]
        self._count[learning] += 1
        raw = np.concatenate(self._split(pads, push, self._sum, self._count, touching))
        filtered = np.where(np.tile(touching, 3), self.filter.step(raw, stamp_ns), 0.0)
        return tuple(filtered.reshape(3, self.n))

    def batch(self, joints, stamps_ns=None):
        """(normal, tangential, squeeze), each (n, F), of a recording (n, F, 3) stamped
        `stamps_ns` (n,): `step` row by row."""
        pads, push, touching = self._pads(np.asarray(joints, dtype=float))
        # Row k's grasp: each finger's first `window` contact rows up to row k.
        order = self._count + np.cumsum(touching, axis=0)
        counted = touching & (order <= self.window)
        sums = self._sum + np.cumsum(np.where(counted[..., None], push, 0.0), axis=0)
        counts = self._count + np.cumsum(counted, axis=0)
        if len(push):
            self._sum, self._count = sums[-1].copy(), counts[-1].copy()
        raw = np.concatenate(self._split(pads, push, sums, counts, touching), axis=-1)
        filtered = self.filter.batch(raw, stamps_ns, np.isfinite(raw).all(axis=-1))
        filtered = np.where(np.tile(touching, 3), filtered, 0.0)
        return tuple(np.moveaxis(filtered.reshape(len(raw), 3, self.n), 1, 0))
