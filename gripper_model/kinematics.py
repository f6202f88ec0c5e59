"""Planar finger kinematics, pure numpy, vectorised over any leading shape.

Each finger lives in its own plane frame: origin at the proximal joint O1, angles as in
the papers' kinematic figures. Points are complex numbers x + iy, so a rotation is a
product and a 2-D cross product is Im(conj(u) * v).

    P1 = a∠θ1                      distal joint O2
    P2 = P1 + b∠(θ1 + θ2 − ψ)      crank tip, where the springs / coupler attach
    P3 = e∠(−γ) + d∠θa             servo lever tip (the servo axis is at e∠(−γ))
    distal phalanx direction ∠(θ1 + θ2)
"""
import cmath
from dataclasses import dataclass

import numpy as np

from .description import FingerGeometry


def cross(u, v):
    """Z component of the 2-D cross product of complex vectors u and v."""
    return (np.conj(u) * v).imag


@dataclass(frozen=True)
class FingerPoints:
    p1: np.ndarray
    p2: np.ndarray
    p3: np.ndarray
    proximal_dir: np.ndarray   # unit vector along the proximal phalanx
    distal_dir: np.ndarray     # unit vector along the distal phalanx


def servo_axis(geo: FingerGeometry) -> complex:
    """The servo's axis in the finger plane, e∠(−γ) from O1."""
    return geo.e * cmath.exp(-1j * geo.gamma)


def finger_points(geo: FingerGeometry, theta_a, theta_1, theta_2) -> FingerPoints:
    proximal_dir = np.exp(1j * theta_1)
    distal_dir = proximal_dir * np.exp(1j * theta_2)
    p1 = geo.a * proximal_dir
    p2 = p1 + distal_dir * (geo.b * cmath.exp(-1j * geo.psi))
    p3 = servo_axis(geo) + geo.d * np.exp(1j * theta_a)
    return FingerPoints(p1, p2, p3, proximal_dir, distal_dir)


def spring_lengths_closed_form(geo: FingerGeometry, theta_a, theta_1, theta_2):
    """Eqs. (1)-(2) of Ruiz-Ruiz et al. 2022 as printed (ψ = π/2): h, θh, c, θc, g, θg.

    Kept as the paper's own statement of the geometry; `finger_points` is what the model
    uses, and the tests check that the two agree.
    """
    h = np.sqrt(geo.a ** 2 + geo.b ** 2 + 2 * geo.a * geo.b * np.sin(theta_2))
    theta_h = theta_1 - np.arcsin(geo.b / h * np.cos(theta_2))
    g = np.sqrt(geo.e ** 2 + geo.d ** 2 + 2 * geo.e * geo.d * np.cos(theta_a + geo.gamma))
    theta_g = np.arcsin(geo.d / g * np.sin(theta_a + geo.gamma)) - geo.gamma
    c = np.sqrt(g ** 2 + h ** 2 - 2 * g * h * np.cos(theta_h - theta_g))
    theta_c = np.pi + theta_g - np.arcsin(h / c * np.sin(theta_h - theta_g))
    return h, theta_h, c, theta_c, g, theta_g


def five_bar_theta1(geo: FingerGeometry, theta_a, theta_2):
    """θ1 of a rigid-coupler finger from the measured θa and θ2 (Ballesteros et al. 2020, eqs. 1-3).

    Closing the loop |P2 − P3| = c: with P2 = r∠θ1, r = a + b∠(θ2 − ψ), and P3 = g∠θg,
    θ1 = θg − arg r + acos((|r|² + g² − c²) / (2|r|g)), the assembly branch of the
    papers' figures (the coupler on the outer side of the finger). NaN where the loop
    cannot close.
    """
    if geo.c is None:
        raise ValueError('five_bar_theta1 needs a rigid coupler length c')
    r = geo.a + geo.b * np.exp(1j * (np.asarray(theta_2, dtype=float) - geo.psi))
    p3 = servo_axis(geo) + geo.d * np.exp(1j * np.asarray(theta_a, dtype=float))
    h, g = np.abs(r), np.abs(p3)
    cos_angle = (h ** 2 + g ** 2 - geo.c ** 2) / (2 * h * g)
    with np.errstate(invalid='ignore'):
        return np.angle(p3) - np.angle(r) + np.arccos(cos_angle)
