"""The forearm's pose in the grasp from the contact geometry (the estimator's `limb_pose`).
Pure numpy, no rclpy.

Each phalanx touches the forearm with a pad at its contact point (c1, c2 along the
phalanx, on its inner face w/2 off the axis: the gripper description). The kinematics
place every pad in the gripper frame; the analytical model's normal force f_n at the pad
says how deep it presses into the soft tissue, δ = f_n / k (k the tissue stiffness under a
pad), so the forearm's undeformed surface passes through pad − δ n (n the pad's inner
normal). The forearm is a cylinder along gripper Y with an elliptical section of
semi-axes (A, B) in the fingers' X-Z plane, turned by the yaw φ about Z: at a finger's
y_i its section is centred at (x − y_i tan φ, z), lateral semi-axis A / cos φ. The pose
(x, z, φ) is the Gauss-Newton least-squares fit of that surface to the 2 F surface points
(the residual of each, (ρ − 1) √(AB) with ρ the point's elliptical radius, is about its
distance from the surface), from the centre and yaw the opposed pads' midpoints give, a
fixed number of iterations, so that a batch and one sample give the same numbers.

The section's size is not observable from two contacts a side (a larger section a little
lower passes through the same points), so (A, B) are a parameter: the median forearm of
the 2020 paper's design range (perimeter 17.7 cm, width/thickness 1.25). What is
published is the displacement from the grasp: the fitted pose minus its mean over the
first `reference_window` samples with every finger in contact (again after
`rereference`, which the estimator's tare calls), which is what `ground_truth/limb_pose`
carries, and which cancels most of a forearm's difference from the median one. A sample
in which a finger does not touch has no pose (NaN): the forearm is not held by all of
them. Liarokapis & Dollar 2016 learn the same post-contact displacement from contact
forces; bench/limb_pose.py sets this fit beside such a random forest.
"""
import numpy as np

from .analytical import AnalyticalModel

MEDIAN_SEMI_AXES = (0.03120, 0.02496)  # m, lateral and vertical: perimeter 17.7 cm, aspect 1.25 (Ramanujan)
TISSUE_STIFFNESS = 865.0              # N/m under one pad: Sneddon's flat punch, E = 50 kPa (docs/simulator.md)
ITERATIONS = 6   # Gauss-Newton steps: 1 nm from convergence in a grasp, 7 µm in the bench's worst (34 mm out)


def pad_surface_points(model: AnalyticalModel, joints, tissue_stiffness: float = TISSUE_STIFFNESS):
    """(points, touching): each pad's point on the forearm's undeformed surface, complex
    x + i z in the gripper frame (..., F, 2) [m], and which fingers touch (..., F)."""
    desc = model.description
    geo, mount = desc.geometry, desc.mount
    joints = np.asarray(joints, dtype=float)
    statics = model.finger_statics(joints)
    proximal = np.exp(1j * joints[..., 1])
    distal = proximal * np.exp(1j * joints[..., 2])
    normal = 1j * np.stack([proximal, distal], -1)
    pad = 0.5 * geo.w * normal
    pad[..., 0] += geo.c1 * proximal
    pad[..., 1] += geo.a * proximal + geo.c2 * distal
    depth = np.maximum(np.stack([statics.proximal_force, statics.distal_force], -1), 0.0) / tissue_stiffness
    surface = pad - depth * normal
    side = model.side[:, None]
    points = -side * (mount.finger_base_x + surface.real) + 1j * (mount.finger_base_z + surface.imag)
    return points, statics.in_contact


def _residual_and_jacobian(pose, points, y, semi_axes):
    """Residuals (..., K) and their Jacobian (..., K, 3) in (x, z, φ)."""
    a, b = semi_axes
    scale = np.sqrt(a * b)
    x, z, phi = pose[..., 0:1], pose[..., 1:2], pose[..., 2:3]
    cos, sin = np.cos(phi), np.sin(phi)
    lateral = points.real - x + y * np.tan(phi)
    u = lateral * (cos / a)
    v = (points.imag - z) * (1.0 / b)
    rho = np.hypot(u, v)
    inverse = scale / np.where(rho > 0, rho, 1.0)
    du, dv = u * inverse, v * inverse
    jacobian = np.empty(points.shape + (3,))
    jacobian[..., 0] = du * (-cos / a)
    jacobian[..., 1] = dv * (-1.0 / b)
    jacobian[..., 2] = du * ((y / cos - lateral * sin) / a)
    return (rho - 1.0) * scale, jacobian


def section_pose(points, touching, y, semi_axes=MEDIAN_SEMI_AXES, iterations: int = ITERATIONS):
    """The forearm's section pose [x, z, φ] (..., 3) [m, m, rad] fitted to pad surface points
    (..., F, 2) of fingers at y (F,); NaN where a finger does not touch."""
    points = np.asarray(points)
    shape = points.shape[:-2]
    flat = points.reshape(shape + (-1,))
    at = np.repeat(np.asarray(y, dtype=float), points.shape[-1])
    pose = np.zeros(shape + (3,))
    # Start where the opposed pads' midpoints put the centre: the mean x of each finger
    # plane's points is its section's centre, x − y tan φ, for a section symmetric in x.
    centre = flat.real.mean(axis=-1)
    tilt = at - at.mean()
    pose[..., 0] = centre
    pose[..., 2] = np.arctan(-(flat.real * tilt).sum(axis=-1) / (tilt * tilt).sum())
    for _ in range(iterations):
        residual, jacobian = _residual_and_jacobian(pose, flat, at, semi_axes)
        transposed = np.swapaxes(jacobian, -1, -2)
        pose = pose - np.linalg.solve(transposed @ jacobian, (transposed @ residual[..., None]))[..., 0]
    held = np.all(touching, axis=-1)
    return np.where(held[..., None], pose, np.nan)


class LimbPose:
    """The forearm's displacement [x, z, φ] in the grasp from the joints of one compliant
    gripper: `batch` over a recording and `step` one sample at a time, the same numbers."""

    def __init__(self, model: AnalyticalModel, reference_window: int = 10,
                 semi_axes=MEDIAN_SEMI_AXES, tissue_stiffness: float = TISSUE_STIFFNESS):
        if int(reference_window) < 1:
            raise ValueError(f'reference_window must be at least 1 sample, got {reference_window}')
        if not (len(semi_axes) == 2 and all(0.0 < float(s) < 1.0 for s in semi_axes)):
            raise ValueError(f'semi_axes must be two lengths in (0, 1) m, got {semi_axes}')
        if not 0.0 < float(tissue_stiffness) < np.inf:
            raise ValueError(f'tissue_stiffness must be positive and finite, got {tissue_stiffness}')
        self.model = model
        self.window = int(reference_window)
        self.semi_axes = tuple(float(s) for s in semi_axes)
        self.tissue_stiffness = float(tissue_stiffness)
        self.rereference()

    def rereference(self):
        """The next `reference_window` samples held by every finger are the grasp again."""
        self._sum = np.zeros(3)
        self._count = 0

    @property
    def learning(self) -> bool:
        """Whether the grasp's reference still takes samples (`step` must see them all)."""
        return self._count < self.window

    def absolute(self, joints):
        """The fitted section pose (..., 3) in the gripper frame, NaN where not held."""
        points, touching = pad_surface_points(self.model, joints, self.tissue_stiffness)
        return section_pose(points, touching, self.model.y, self.semi_axes)

    def step(self, joints):
        """The (3,) displacement of one (F, 3) sample; NaN when a finger does not touch."""
        joints = np.asarray(joints, dtype=float)
        if not np.all(joints[:, 2] >= self.model.description.contact_threshold):
            return np.full(3, np.nan)      # not held (the analytical model's in_contact): no fit
        pose = self.absolute(joints)
        if not np.isfinite(pose).all():
            return np.full(3, np.nan)
        if self._count < self.window:
            self._sum = self._sum + pose
            self._count += 1
        return pose - self._sum / self._count

    def batch(self, joints):
        """(n, 3) displacements of a recording (n, F, 3): `step` row by row."""
        pose = self.absolute(joints)
        held = np.isfinite(pose).all(axis=-1)
        order = self._count + np.cumsum(held)
        counted = held & (order <= self.window)
        sums = self._sum + np.cumsum(np.where(counted[:, None], pose, 0.0), axis=0)
        counts = self._count + np.cumsum(counted)
        if len(pose):
            self._sum, self._count = sums[-1].copy(), int(counts[-1])
        return np.where(held[:, None], pose - sums / np.maximum(counts, 1)[:, None], np.nan)
