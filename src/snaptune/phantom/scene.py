r"""What tissue is where: analytic classification of points for the phantom renderer.

Two frames:

* the **template frame** (before deformation and pose) holds the aortic root exactly as the
  template builder defines it — lumen radius R(theta, z), crown, leaflet shells (rays from
  an apex near the axis, height profile, thickness along the normal), the LV (a circular
  arc of length L bent by ``lv_tilt``, quadratic flare, wall along the normal) continued
  below the modelled part towards an apex — plus a left-atrium-like chamber, a
  pulmonary-artery-like vessel, the mediastinal fat around the heart and calcium nodules;
* the **body frame** (world axes, origin at the root centre) holds what does not move with
  the heart: the body outline (fat), two lungs, a spine-like column of vertebrae with
  discs, and the descending aorta.

Labels are painted in priority order; later (more specific) structures win.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..template.build import column_angles
from ..template.params import TemplateParams
from ..template.shape import RootShape

# label ids
BACKGROUND, FAT, LUNG, BONE, MARROW, DISC, BLOOD, RIGHT_BLOOD, WALL, MYOCARDIUM, LEAFLET, CALCIUM = range(12)
LABEL_NAMES = [
    "background", "fat", "lung", "bone", "marrow", "disc", "blood", "right_blood", "wall", "myocardium", "leaflet", "calcium",
]

#: the LV beyond the meshed outflow part: an ellipsoidal body of this half-length (mm) and
#: equatorial radius max(1.2 r_lv, 22 mm), closing at the apex
LV_BODY_HALF_LENGTH = 45.0
#: radius (mm) of a sphere about the root centre (template frame) holding every heart structure
HEART_RADIUS = 150.0
#: mediastinal fat ellipsoid (centre, semi-axes; template frame, mm) enclosing the chambers
MEDIASTINUM = ((8.0, 0.0, -38.0), (80.0, 68.0, 108.0))
PA_START, PA_END = (16.0, -31.0, -10.0), (10.0, -35.0, 70.0)
#: chambers around the root (template frame, mm): centre, semi-axes, wall, blood label
CHAMBERS = (
    ((-4.0, 37.0, 0.0), (28.0, 18.0, 22.0), 2.5, BLOOD),  # left atrium
    ((-37.0, 6.0, -10.0), (21.0, 24.0, 30.0), 2.5, RIGHT_BLOOD),  # right atrium
    ((16.0, -38.0, -30.0), (36.0, 17.0, 44.0), 4.0, RIGHT_BLOOD),  # right ventricle
)


def _ellipsoid(p: np.ndarray, centre, radii) -> np.ndarray:
    d = (p - np.asarray(centre, dtype=p.dtype)) / np.asarray(radii, dtype=p.dtype)
    return (d * d).sum(-1) <= 1.0


def _column(p: np.ndarray, x: float, y: float, radius: float) -> np.ndarray:
    """Points within ``radius`` of the vertical line through (x, y) (a body-frame column)."""
    dx, dy = p[:, 0] - x, p[:, 1] - y
    return dx * dx + dy * dy <= radius * radius


def _tube(p: np.ndarray, a, b, radius: float) -> np.ndarray:
    """Points within ``radius`` of the segment a-b."""
    a, b = np.asarray(a, dtype=p.dtype), np.asarray(b, dtype=p.dtype)
    ab = b - a
    t = np.clip(((p - a) @ ab) / (ab @ ab), 0.0, 1.0)
    d = p - (a + t[:, None] * ab)
    return (d * d).sum(-1) <= radius * radius


@dataclass
class Nodule:
    """A calcium deposit: a sphere in the template frame (mm)."""

    centre: np.ndarray
    radius: float
    site: str


class Valve:
    """Leaflet shells of the template, as look-up tables over the angle about each apex."""

    def __init__(self, p: TemplateParams, shape: RootShape):
        self.p, self.shape = p, shape
        n = p.n_leaflets
        self.apex_offset = (p.coaptation_gap / 2.0) / np.sin(np.pi / n)
        cols = column_angles(shape, 256).reshape(n, -1)  # fine columns: 257 per leaflet
        self.tables = []
        for k in range(n):
            mid = shape.commissures[k] + shape.sector / 2.0
            apex = self.apex_offset * np.array([np.cos(mid), np.sin(mid)])
            zc = shape.crown(cols[k])
            w = shape.lumen_point(cols[k], zc)
            rel = w[:, :2] - apex
            psi = np.unwrap(np.arctan2(rel[:, 1], rel[:, 0]))
            self.tables.append((apex, mid, psi, np.linalg.norm(rel, axis=1), zc))

    def surfaces(self, q: np.ndarray, k: int):
        """For points q (N, 3): inside-sector mask, rho, ventricular height, vertical thickness."""
        p = self.p
        apex, mid, psi_t, length_t, zc_t = self.tables[k]
        rel = q[:, :2] - apex
        r = np.sqrt((rel * rel).sum(-1))
        psi = np.arctan2(rel[:, 1], rel[:, 0])
        psi = psi_t[0] + np.mod(psi - psi_t[0] + np.pi / 8, 2 * np.pi) - np.pi / 8  # unwrap near the table
        inside = (psi >= psi_t[0]) & (psi <= psi_t[-1])
        length = np.interp(psi, psi_t, length_t)
        zc = np.interp(psi, psi_t, zc_t)
        dzc = np.gradient(zc_t, psi_t)
        dzc = np.interp(psi, psi_t, dzc)
        span = np.maximum(length - p.free_edge_inset, 1e-3)
        rho = (r - p.free_edge_inset) / span
        rc = np.clip(rho, 0.0, 1.0)
        base = 1.0 - rc * rc
        profile = 1.0 - base ** p.leaflet_billow
        zv = p.coaptation_height + (zc - p.coaptation_height) * profile
        slope_r = (zc - p.coaptation_height) * p.leaflet_billow * base ** (p.leaflet_billow - 1.0) * 2.0 * rc / span
        slope_t = dzc * profile / np.maximum(r, 1e-3)
        thickness = p.leaflet_thickness * np.sqrt(1.0 + slope_r**2 + slope_t**2)
        return inside & (rho >= 0.0) & (rho <= 1.0), rho, zv, thickness

    def point(self, k: int, frac: float, rho: float) -> tuple[np.ndarray, float]:
        """Aortic-side surface point of leaflet k at angular fraction ``frac`` and ``rho``."""
        apex, mid, psi_t, length_t, _ = self.tables[k]
        psi = psi_t[0] + frac * (psi_t[-1] - psi_t[0])
        r = self.p.free_edge_inset + rho * (np.interp(psi, psi_t, length_t) - self.p.free_edge_inset)
        q = np.array([[apex[0] + r * np.cos(psi), apex[1] + r * np.sin(psi), 0.0]])
        _, _, zv, thick = self.surfaces(q, k)
        q[0, 2] = zv[0] + thick[0]
        return q[0], float(thick[0])


class HeartScene:
    """Template-frame labels of one case."""

    def __init__(self, p: TemplateParams, nodules: list[Nodule]):
        self.p, self.shape = p, RootShape(p)
        self.valve = Valve(p, self.shape)
        self.nodules = nodules
        self.z_base = -p.root_base_height
        self.z_top = p.sinus_height + p.ascending_length + 60.0  # the aorta runs on out of view

    # -------------------------------------------------------------- LV
    def _lv(self, q: np.ndarray):
        """(u, in-plane radius) of points w.r.t. the LV axis arc; u = 0 at the root base."""
        p = self.p
        alpha = np.deg2rad(p.lv_tilt)
        if alpha < 1e-6:
            u = (self.z_base - q[:, 2]) / p.lv_length
            return u, np.sqrt(q[:, 0] ** 2 + q[:, 1] ** 2)
        rc = p.lv_length / alpha
        beta = np.arctan2(self.z_base - q[:, 2], rc - q[:, 0])
        u = beta / alpha
        # beyond the meshed part the axis continues straight along its last direction
        ub = np.minimum(u, 1.0)
        cx = rc - rc * np.cos(alpha * ub)
        cz = self.z_base - rc * np.sin(alpha * ub)
        e1 = np.stack([np.cos(alpha * ub), np.sin(alpha * ub)], -1)
        axis = np.stack([np.sin(alpha * ub), -np.cos(alpha * ub)], -1)
        rel = np.stack([q[:, 0] - cx, q[:, 2] - cz], -1)
        along = (rel * axis).sum(-1)
        beyond = u > 1.0
        u = np.where(beyond, 1.0 + along / p.lv_length, u)
        d1 = (rel * e1).sum(-1)
        return u, np.sqrt(d1 * d1 + q[:, 1] ** 2)

    def _lv_radii(self, u: np.ndarray):
        """Endocardial radius and wall extent (radial) along the LV, incl. the body beyond."""
        p = self.p
        ra, rl = self.shape.r_annulus, p.lv_diameter / 2.0
        uc = np.clip(u, 0.0, 1.0)
        endo = ra + (rl - ra) * uc * uc
        slope = 2.0 * (rl - ra) * uc / p.lv_length
        wall = p.lv_wall_thickness * np.sqrt(1.0 + slope * slope)
        big, half = max(1.2 * rl, 22.0), LV_BODY_HALF_LENGTH
        s0 = half * np.sqrt(1.0 - (rl / big) ** 2)
        s = (u - 1.0) * p.lv_length  # mm beyond the meshed part
        body = big * np.sqrt(np.clip(1.0 - ((s - s0) / half) ** 2, 0.0, None))
        endo = np.where(u > 1.0, body, endo)
        return endo, wall

    @property
    def lv_end(self) -> float:
        """u of the LV apex (endocardium)."""
        p = self.p
        big = max(1.2 * p.lv_diameter / 2.0, 22.0)
        s0 = LV_BODY_HALF_LENGTH * np.sqrt(1.0 - (p.lv_diameter / 2.0 / big) ** 2)
        return 1.0 + (s0 + LV_BODY_HALF_LENGTH) / p.lv_length

    # -------------------------------------------------------------- all
    def labels(self, q: np.ndarray) -> np.ndarray:
        """Label per template-frame point (N, 3); BACKGROUND where the heart is absent."""
        lab = np.zeros(len(q), dtype=np.uint8)
        # the heart and its vessels lie in the mediastinum, the aorta and the PA run upwards
        r2 = q[:, 0] ** 2 + q[:, 1] ** 2
        region = _ellipsoid(q, MEDIASTINUM[0], MEDIASTINUM[1]) | ((q[:, 2] > 0.0) & (r2 < 40.0**2)) | _tube(q, PA_START, PA_END, 13.5)
        idx = np.flatnonzero(region)
        lab[idx] = self._heart(q[idx])
        return lab

    def _heart(self, q: np.ndarray) -> np.ndarray:
        p, shape = self.p, self.shape
        lab = np.zeros(len(q), dtype=np.uint8)
        # mediastinal fat around the heart; atria, right ventricle and pulmonary artery
        lab[_ellipsoid(q, *MEDIASTINUM)] = FAT
        for centre, radii, wall, blood in CHAMBERS:
            lab[_ellipsoid(q, centre, tuple(r + wall for r in radii))] = MYOCARDIUM
            lab[_ellipsoid(q, centre, radii)] = blood
        lab[_tube(q, PA_START, PA_END, 13.5)] = WALL
        lab[_tube(q, PA_START, PA_END, 12.0)] = RIGHT_BLOOD
        # LV: meshed outflow part (0 <= u <= 1) and its body beyond, to the apex
        lower = np.flatnonzero(q[:, 2] < self.z_base + 1.0)
        u, rad = self._lv(q[lower])
        endo, wall = self._lv_radii(u)
        end = self.lv_end
        in_lv = (u >= 0.0) & (u <= end + p.lv_wall_thickness / p.lv_length)
        lab[lower[in_lv & (rad <= endo + wall)]] = MYOCARDIUM
        lab[lower[in_lv & (u <= end) & (rad < endo)]] = BLOOD
        # aortic wall and lumen
        z = q[:, 2]
        root = (z >= self.z_base) & (z <= self.z_top)
        theta = np.arctan2(q[root, 1], q[root, 0])
        zr = z[root]
        radius = shape.radius(theta, zr)
        dr = (shape.radius(theta, zr + 0.05) - shape.radius(theta, zr - 0.05)) / 0.1
        r = np.sqrt(q[root, 0] ** 2 + q[root, 1] ** 2)
        sub = lab[root]
        sub[r < radius + p.wall_thickness * np.sqrt(1.0 + dr * dr)] = WALL
        sub[r < radius] = BLOOD
        lab[root] = sub
        # leaflets inside the valve region
        region = (z > self.z_base - 1.0) & (z < p.commissure_height + 3.0) & (np.sqrt(q[:, 0] ** 2 + q[:, 1] ** 2) < shape.r_annulus + p.sinus_depth + 1.0)
        idx = np.flatnonzero(region)
        for k in range(p.n_leaflets):
            inside, _, zv, thick = self.valve.surfaces(q[idx], k)
            hit = inside & (q[idx, 2] >= zv) & (q[idx, 2] <= zv + thick)
            lab[idx[hit]] = LEAFLET
        for nod in self.nodules:
            lab[((q - nod.centre.astype(q.dtype)) ** 2).sum(-1) <= nod.radius**2] = CALCIUM
        return lab


def body_labels(b: np.ndarray) -> np.ndarray:
    """Labels of body-frame points (origin at the root centre, LPS axes)."""
    lab = np.full(len(b), FAT, dtype=np.uint8)
    x, y, z = b[:, 0], b[:, 1], b[:, 2]
    outside = ((x / 165.0) ** 2 + ((y - 25.0) / 125.0) ** 2) > 1.0
    lab[_ellipsoid(b, (-78.0, 20.0, 10.0), (62.0, 95.0, 150.0))] = LUNG
    lab[_ellipsoid(b, (84.0, 20.0, 10.0), (64.0, 95.0, 150.0))] = LUNG
    # vertebral column: bodies 24 mm high with 6 mm discs, plus the posterior arch
    spine = _column(b, 0.0, 78.0, 17.0)
    marrow = _column(b, 0.0, 78.0, 15.0)
    phase = np.mod(z + 7.0, 30.0)
    disc, end_plate = phase < 6.0, phase < 7.5
    lab[spine] = BONE
    lab[marrow & ~end_plate] = MARROW
    lab[spine & disc] = DISC
    lab[_column(b, 0.0, 104.0, 7.0) & ~disc] = BONE
    lab[_column(b, 26.0, 56.0, 12.5)] = WALL
    lab[_column(b, 26.0, 56.0, 11.0)] = BLOOD
    lab[outside] = BACKGROUND
    return lab


def sample_nodules(rng: np.random.Generator, level: str, scene_params: TemplateParams) -> list[Nodule]:
    """Calcium nodules on the aortic side of leaflets (near attachment and commissures) and
    on the annulus / sinus wall, each touching the tissue and protruding from it."""
    if level == "none":
        return []
    count = int(rng.integers(1, 5)) if level == "mild" else int(rng.integers(8, 17))
    if level == "mild" and rng.random() < 0.15:
        return []  # calcium-free cases exist in every cohort
    lo, hi = (0.8, 1.6) if level == "mild" else (1.2, 2.8)
    shape = RootShape(scene_params)
    valve = Valve(scene_params, shape)
    nodules = []
    for _ in range(count):
        radius = float(rng.uniform(lo, hi))
        if rng.random() < 0.6:
            k = int(rng.integers(scene_params.n_leaflets))
            frac = float(np.clip(rng.beta(0.5, 0.5), 0.02, 0.98))
            point, _ = valve.point(k, frac, float(rng.uniform(0.7, 0.95)))
            centre = point + np.array([0.0, 0.0, 0.45 * radius])
            site = f"leaflet_{k + 1}"
        else:
            theta = float(rng.uniform(-np.pi, np.pi))
            z = float(rng.uniform(-1.0, 0.6 * scene_params.commissure_height))
            r = float(shape.radius(np.array(theta), np.array(z)))
            centre = np.array([(r - 0.45 * radius) * np.cos(theta), (r - 0.45 * radius) * np.sin(theta), z])
            site = "aorta"
        nodules.append(Nodule(centre, radius, site))
    return nodules
