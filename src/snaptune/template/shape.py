r"""Analytic shape of the aortic root in the template frame (mm, radians).

    z
    ^        ascending aorta, radius R_stj -> R_asc
    |  ___________________________  z = H_stj (sinotubular junction)
    | (   sinus    )(   sinus    )   lumen radius R(theta, z) = R0(z) + D S(z) B(theta)
    |  \  /\  commissure  /\  /      crown z_c(theta): leaflet attachment line,
    |   \/  \____________/  \/       h_c at the commissures, 0 at the nadirs
    +----------------------------->  z = 0 annulus (nadirs), root base at z = -h_base

B(theta) = sin(pi phi)^2 with phi in [0, 1] the position between the two commissures of a
sinus; S(z) = sin(pi z / H_stj)^2 for 0 <= z <= H_stj (zero slope at the annulus);
R0 blends the annulus radius to the STJ radius with a smoothstep.
The crown is z_c = h_c (1 - sin(pi phi)^p) with p = CROWN_EXPONENT.
"""

from __future__ import annotations

import numpy as np

from .params import TemplateParams

CROWN_EXPONENT = 1.5


def smoothstep(t: np.ndarray) -> np.ndarray:
    """3t² - 2t³ clamped to [0, 1]: zero slope at both ends."""
    t = np.clip(t, 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


class RootShape:
    """Lumen surface, crown and commissure angles of one parameter set."""

    def __init__(self, p: TemplateParams):
        self.p = p
        self.n = p.n_leaflets
        self.r_annulus = p.annulus_diameter / 2.0
        self.r_stj = self.r_annulus * p.stj_ratio
        self.r_asc = self.r_stj * p.ascending_ratio
        self.sector = 2.0 * np.pi / self.n
        #: commissure angles; the first leaflet's nadir points along +x (LPS: towards the patient's left)
        self.commissures = -self.sector / 2.0 + self.sector * np.arange(self.n)

    def phase(self, theta: np.ndarray) -> np.ndarray:
        """Position phi in [0, 1) of angle theta within its sector (0 at a commissure)."""
        return np.mod(theta - self.commissures[0], self.sector) / self.sector

    def crown(self, theta: np.ndarray) -> np.ndarray:
        """Height (mm) of the leaflet attachment line at angle theta."""
        return self.p.commissure_height * (1.0 - np.sin(np.pi * self.phase(theta)) ** CROWN_EXPONENT)

    def radius(self, theta: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Lumen radius (mm) at angle theta and height z."""
        p = self.p
        h = p.sinus_height
        r0 = self.r_annulus + (self.r_stj - self.r_annulus) * smoothstep(z / h)
        r0 = np.where(z > h, self.r_stj + (self.r_asc - self.r_stj) * smoothstep((z - h) / p.ascending_length), r0)
        s = np.where((z > 0) & (z < h), np.sin(np.pi * np.clip(z / h, 0.0, 1.0)) ** 2, 0.0)
        b = np.sin(np.pi * self.phase(theta)) ** 2
        return r0 + p.sinus_depth * s * b

    def lumen_point(self, theta: np.ndarray, z: np.ndarray) -> np.ndarray:
        """(…, 3) points of the lumen surface."""
        r = self.radius(theta, z)
        return np.stack([r * np.cos(theta), r * np.sin(theta), np.broadcast_to(z, r.shape)], axis=-1)

    def lumen_normal(self, theta: np.ndarray, z: np.ndarray, h: float = 1e-5) -> np.ndarray:
        """(…, 3) outward unit normals of the lumen surface (central differences)."""
        dt = (self.lumen_point(theta + h, z) - self.lumen_point(theta - h, z)) / (2 * h)
        dz = (self.lumen_point(theta, z + h) - self.lumen_point(theta, z - h)) / (2 * h)
        n = np.cross(dt, dz)
        return n / np.linalg.norm(n, axis=-1, keepdims=True)
