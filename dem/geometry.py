"""Parametric tool meshes of the sample chain (one source of truth for the DEM and the MJCF assets).

Every function returns a ``trimesh.Trimesh`` in metres, in the part's own frame (documented per
function), made of closed, consistently wound components whose face normals point out of the
material. Thin parts (guide, cup, door, scoop) are solid shells of a given wall thickness, so a
particle sees two-sided walls. Retention features are separate closed components placed inside the
cup (they may touch or overlap the walls and each other; no boolean union is done), so the mesh
volume is the sum of the component volumes.

``element_size_m`` is the target triangle edge length: it sets the DEM cost (the dissertation's
meshes use 1 mm, tables 4.3, 4.30, 4.33, 4.34, 4.38). Curves are tessellated with chords, so
volumes and areas fall short of the smooth shape by a relative amount below ``(h/R)**2 / 6`` for
chord length ``h`` on a radius ``R`` (inscribed polygon).
"""

from __future__ import annotations

import difflib
import inspect
import math
import numbers
from typing import Callable

import numpy as np
import trimesh

from dem.errors import InputError

RETENTION_KINDS = ("none", "labyrinth1", "labyrinth2", "labyrinth3", "grid")


def _positive(where: str, name: str, value: float) -> float:
    if (not isinstance(value, numbers.Real) or isinstance(value, bool) or not value > 0
            or not math.isfinite(value)):
        raise InputError(f"{where}.{name}",
                         f"must be a positive finite number (SI units), got {value!r}")
    return float(value)


class _Builder:
    """Accumulates shared vertices and triangles of one closed component."""

    def __init__(self):
        self.points: list[np.ndarray] = []
        self.faces: list[np.ndarray] = []
        self.count = 0

    def add(self, points: np.ndarray) -> np.ndarray:
        points = np.asarray(points, dtype=float)
        n = int(np.prod(points.shape[:-1]))
        index = np.arange(self.count, self.count + n).reshape(points.shape[:-1])
        self.points.append(points.reshape(-1, 3))
        self.count += n
        return index

    def tri(self, faces) -> None:
        self.faces.append(np.asarray(faces, dtype=np.int64).reshape(-1, 3))

    def quads(self, a, b, c, d) -> None:
        """Quads (a, b, c, d) counter-clockwise seen from outside, split into two triangles."""
        a, b, c, d = (np.asarray(x).ravel() for x in (a, b, c, d))
        self.tri(np.stack([a, b, c], 1))
        self.tri(np.stack([a, c, d], 1))

    def loft(self, rings: np.ndarray, closed_loop: bool = True) -> None:
        """Quads between consecutive index rings ``rings[k, i]``; loop i counter-clockwise."""
        i0 = rings[:-1]
        i1 = rings[1:]
        if closed_loop:
            j0, j1 = np.roll(i0, -1, axis=1), np.roll(i1, -1, axis=1)
        else:
            i0, i1, j0, j1 = i0[:, :-1], i1[:, :-1], i0[:, 1:], i1[:, 1:]
        self.quads(i0, j0, j1, i1)

    def tri_matching(self, faces) -> None:
        """Add a cap, flipped if needed so that its edges run against those already present."""
        faces = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
        present = {tuple(e) for f in self.faces for e in f[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)}
        cap_edges = faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
        same = sum(tuple(e) in present for e in cap_edges)
        self.tri(faces[:, ::-1] if same else faces)

    def mesh(self) -> trimesh.Trimesh:
        mesh = trimesh.Trimesh(np.vstack(self.points), np.vstack(self.faces), process=False)
        if mesh.volume < 0:
            mesh.invert()
        return mesh


def _cap(builder: _Builder, loop_index: np.ndarray, outline: np.ndarray, centre: np.ndarray,
         z: float, h: float, up: bool, convex: bool) -> None:
    """Triangulate a star-shaped (about `centre`) planar outline at height `z` with scaled rings.

    `loop_index` are the builder indices of the outline (counter-clockwise seen from +z); `up`
    says whether the face normal is +z. A convex outline gets rings resampled to spacing ~h and
    zipped together (near-isotropic triangles); any other star-shaped outline keeps its vertex
    count on every ring, so each quad lies in the cone of one outline edge and stays valid.
    """
    radius = np.max(np.linalg.norm(outline - centre, axis=1))
    n_rings = max(1, math.ceil(radius / h))
    closed = np.vstack([outline, outline[:1]])
    seg = np.linalg.norm(np.diff(closed, axis=0), axis=1)
    frac = np.concatenate([[0.0], np.cumsum(seg)]) / seg.sum()
    rings, params = [loop_index], [frac[:-1]]
    for k in range(n_rings - 1, 0, -1):
        if convex:
            m = max(3, math.ceil(len(outline) * k / n_rings))
            sigma = np.arange(m) / m
            points = np.column_stack([np.interp(sigma, frac, closed[:, 0]),
                                      np.interp(sigma, frac, closed[:, 1])])
        else:
            sigma, points = frac[:-1], outline
        scaled = centre + (points - centre) * (k / n_rings)
        rings.append(builder.add(np.column_stack([scaled, np.full(len(scaled), z)])))
        params.append(sigma)
    centre_index = builder.add(np.array([[centre[0], centre[1], z]]))[0]
    triangles = []
    for outer, t_out, inner, t_in in zip(rings[:-1], params[:-1], rings[1:], params[1:]):
        triangles += _zip(outer, t_out, inner, t_in)
    last = rings[-1]
    triangles += [(last[j], last[(j + 1) % len(last)], centre_index) for j in range(len(last))]
    triangles = np.array(triangles)
    builder.tri(triangles if up else triangles[:, ::-1])


def _zip(outer: np.ndarray, t_out: np.ndarray, inner: np.ndarray, t_in: np.ndarray) -> list:
    """Counter-clockwise triangles between two nested loops parameterised by t in [0, 1)."""
    n, m = len(outer), len(inner)
    t_out = np.append(t_out, 1 + t_out[0])
    t_in = np.append(t_in, 1 + t_in[0])
    i = j = 0
    triangles = []
    while i < n or j < m:
        if j >= m or (i < n and t_out[i + 1] <= t_in[j + 1]):
            triangles.append((outer[i], outer[(i + 1) % n], inner[j % m]))
            i += 1
        else:
            triangles.append((outer[i % n], inner[(j + 1) % m], inner[j]))
            j += 1
    return triangles


def _prism(outline: np.ndarray, centre: np.ndarray, z0: float, z1: float, h: float,
           convex: bool = True) -> _Builder:
    """Closed prism of a star-shaped counter-clockwise outline [n, 2] between heights z0 < z1."""
    n_z = max(1, math.ceil((z1 - z0) / h))
    builder = _Builder()
    zs = np.linspace(z0, z1, n_z + 1)
    rings = builder.add(
        np.stack([np.column_stack([outline, np.full(len(outline), z)]) for z in zs])
    )
    builder.loft(rings)
    _cap(builder, rings[0], outline, centre, z0, h, up=False, convex=convex)
    _cap(builder, rings[-1], outline, centre, z1, h, up=True, convex=convex)
    return builder


def _polyline(points: np.ndarray, h: float) -> np.ndarray:
    """Subdivide the open polyline `points` [k, 2] into segments of length <= h (last point out)."""
    out = []
    for p, q in zip(points[:-1], points[1:]):
        n = max(1, math.ceil(np.linalg.norm(q - p) / h))
        out.append(p + (q - p) * (np.arange(n) / n)[:, None])
    return np.vstack(out)


# --------------------------------------------------------------------------------------------
# Dual-Rasp cutter (tables 4.3, 4.17, 4.30)


def cutter_outline(*, core_diameter_m: float, n_teeth: int, tooth_length_m: float,
                   tooth_thickness_m: float, element_size_m: float) -> np.ndarray:
    """Counter-clockwise cross-section [n, 2] of the cutter: core circle plus radial teeth.

    Tooth k is centred on the angle ``2 pi k / n_teeth`` from +x; its flat tip lies at radius
    ``core_diameter_m / 2 + tooth_length_m``; its sides meet the core circle.
    """
    rc = core_diameter_m / 2
    ro = rc + tooth_length_m
    half_t = tooth_thickness_m / 2
    alpha = math.asin(half_t / rc)
    x0 = math.sqrt(rc**2 - half_t**2)
    h = element_size_m
    tooth = _polyline(np.array([[x0, -half_t], [ro, -half_t], [ro, half_t], [x0, half_t]]), h)
    tooth = np.vstack([tooth, [[x0, half_t]]])
    pitch = 2 * math.pi / n_teeth
    arc_angle = pitch - 2 * alpha
    n_arc = max(2, math.ceil(arc_angle * rc / h))
    arc = alpha + arc_angle * np.arange(1, n_arc) / n_arc
    pieces = []
    for k in range(n_teeth):
        c, s = math.cos(k * pitch), math.sin(k * pitch)
        rot = np.array([[c, -s], [s, c]])
        pieces.append(tooth @ rot.T)
        phi = k * pitch + arc
        pieces.append(rc * np.column_stack([np.cos(phi), np.sin(phi)]))
    return np.vstack(pieces)


def cutter_cross_section_area_m2(*, core_diameter_m: float, n_teeth: int, tooth_length_m: float,
                                 tooth_thickness_m: float) -> float:
    """Exact area of the smooth cross-section: core disc plus the part of each tooth outside it."""
    rc = core_diameter_m / 2
    t = tooth_thickness_m
    alpha = math.asin(t / (2 * rc))
    x0 = math.sqrt(rc**2 - (t / 2) ** 2)
    segment = rc**2 * alpha - (t / 2) * x0
    return math.pi * rc**2 + n_teeth * (t * (rc + tooth_length_m - x0) - segment)


def dual_rasp_cutter(*, core_diameter_m: float = 0.007, n_teeth: int = 6,
                     tooth_length_m: float | None = None, outer_diameter_m: float | None = None,
                     tooth_thickness_m: float = 0.001, length_m: float = 0.030,
                     element_size_m: float = 0.001) -> trimesh.Trimesh:
    """Dual-Rasp cutting head: cylindrical core with straight, uniformly spaced radial teeth.

    Defaults: core 7 mm, 6 teeth 3 mm long x 1 mm thick, 30 mm long (tables 4.3, 4.30), outer
    diameter 13 mm (table 4.17 baseline). Give either `tooth_length_m` or `outer_diameter_m`
    (``outer = core + 2 * tooth_length``); both must agree if both are given.

    Frame: cutter axis = +z, base face at z = 0, free end at z = `length_m`; tooth 0 along +x.
    """
    where = "dual_rasp_cutter"
    core = _positive(where, "core_diameter_m", core_diameter_m)
    thick = _positive(where, "tooth_thickness_m", tooth_thickness_m)
    length = _positive(where, "length_m", length_m)
    h = _positive(where, "element_size_m", element_size_m)
    if not isinstance(n_teeth, numbers.Integral) or isinstance(n_teeth, bool) or n_teeth < 1:
        raise InputError(f"{where}.n_teeth", f"must be an integer >= 1, got {n_teeth!r}")
    if tooth_length_m is None and outer_diameter_m is None:
        tooth_length_m = 0.003
    if outer_diameter_m is not None:
        outer = _positive(where, "outer_diameter_m", outer_diameter_m)
        derived = (outer - core) / 2
        if tooth_length_m is not None and abs(tooth_length_m - derived) > 1e-12:
            raise InputError(f"{where}.outer_diameter_m",
                             f"{outer} m disagrees with core {core} m + 2 x tooth "
                             f"{tooth_length_m} m; give only one of tooth_length_m / "
                             "outer_diameter_m")
        if derived <= 0:
            raise InputError(f"{where}.outer_diameter_m",
                             f"must exceed core_diameter_m = {core} m, got {outer} m")
        tooth_length_m = derived
    tooth = _positive(where, "tooth_length_m", tooth_length_m)
    if thick >= core:
        raise InputError(f"{where}.tooth_thickness_m",
                         f"must be below core_diameter_m = {core} m, got {thick} m")
    if n_teeth * 2 * math.asin(thick / core) >= 2 * math.pi:
        raise InputError(f"{where}.n_teeth",
                         f"{n_teeth} teeth of {thick} m do not fit around a {core} m core")
    outline = cutter_outline(core_diameter_m=core, n_teeth=n_teeth, tooth_length_m=tooth,
                             tooth_thickness_m=thick, element_size_m=h)
    return _prism(outline, np.zeros(2), 0.0, length, h, convex=False).mesh()


# --------------------------------------------------------------------------------------------
# Tri-axial ellipsoidal guide (table 4.33)


def ellipsoid_point(u: np.ndarray, v: np.ndarray, a: float, b_el: float, b_az: float) -> np.ndarray:
    """Point of the ellipsoid x²/a² + y²/b_az² + z²/b_el² = 1 at polar u (from +x), azimuth v.

    v is measured about the x axis from +y towards +z.
    """
    return np.stack([a * np.cos(u), b_az * np.sin(u) * np.cos(v), b_el * np.sin(u) * np.sin(v)], -1)


def ellipsoidal_guide(*, semi_major_axis_m: float = 0.108, semi_minor_elevation_m: float = 0.068,
                      semi_minor_azimuth_m: float = 0.050, polar_start_deg: float = 15.0,
                      polar_end_deg: float = 141.0, azimuth_start_deg: float = 0.0,
                      azimuth_end_deg: float = 180.0, thickness_m: float = 0.001,
                      element_size_m: float = 0.001) -> trimesh.Trimesh:
    """Sample transport guide: a shell patch of a tri-axial ellipsoid (table 4.33, §4.3.2).

    Frame: ellipsoid centre at the origin; +x along the semi-major axis (108 mm; the 40 deg
    inclination to the horizontal is a mounting pose, applied in the model); +z along the
    elevation-plane semi-minor axis (68 mm); +y along the azimuth-plane semi-minor axis (50 mm).
    The elevation-plane foci are at x = -/+ sqrt(a² - b_el²) (rasp tip, cup inlet). The patch
    spans polar angle u (from +x) and azimuth v (about x, from +y to +z). Defaults: v 0-180 deg,
    the upper half, whose rim lies in the azimuth plane (x-y), so that the guide contains the
    azimuth-plane ellipse that focuses the flow across (figure 4.37) and its footprint in that
    plane is the 2 x 50 mm wide ellipse the 95 mm wide cup matches (§4.3.2: the cup's inlet lies
    in that plane, just below the guide); u 15-141 deg runs from past the cup focus (u = 39 deg)
    to the rasp focus (u = 141.0 deg), so the rim stays level with the rasp focus (ground
    clearance, §4.3.2; behind it the rim would dip below the focus). The angular extent is not
    given in the dissertation. The outer face lies on the ellipsoid; the inner face is offset
    inwards along the exact normal by `thickness_m`.
    """
    where = "ellipsoidal_guide"
    a = _positive(where, "semi_major_axis_m", semi_major_axis_m)
    b_el = _positive(where, "semi_minor_elevation_m", semi_minor_elevation_m)
    b_az = _positive(where, "semi_minor_azimuth_m", semi_minor_azimuth_m)
    t = _positive(where, "thickness_m", thickness_m)
    h = _positive(where, "element_size_m", element_size_m)
    if b_el > a or b_az > a:
        raise InputError(f"{where}.semi_major_axis_m",
                         f"must be the largest semi-axis, got {a} m < {max(b_el, b_az)} m")
    if not 0 < polar_start_deg < polar_end_deg < 180:
        raise InputError(f"{where}.polar_start_deg",
                         f"need 0 < polar_start_deg < polar_end_deg < 180, got "
                         f"{polar_start_deg}, {polar_end_deg}")
    if not -360 < azimuth_start_deg < azimuth_end_deg < azimuth_start_deg + 360:
        raise InputError(f"{where}.azimuth_start_deg",
                         f"need azimuth_start_deg < azimuth_end_deg < start + 360, got "
                         f"{azimuth_start_deg}, {azimuth_end_deg}")
    min_radius = min(b_el, b_az) ** 2 / a
    if t >= min_radius:
        raise InputError(f"{where}.thickness_m",
                         f"must be below the smallest radius of curvature {min_radius:.4g} m")
    u = np.radians([polar_start_deg, polar_end_deg])
    v = np.radians([azimuth_start_deg, azimuth_end_deg])
    dense = np.linspace(0, 1, 513)
    along_u = ellipsoid_point(u[0] + (u[1] - u[0]) * dense, np.full(513, v.mean()), a, b_el, b_az)
    along_v = ellipsoid_point(np.full(513, math.pi / 2), v[0] + (v[1] - v[0]) * dense,
                              a, b_el, b_az)
    n_u = max(2, math.ceil(np.linalg.norm(np.diff(along_u, axis=0), axis=1).sum() / h))
    n_v = max(2, math.ceil(np.linalg.norm(np.diff(along_v, axis=0), axis=1).sum() / h))
    uu, vv = np.meshgrid(np.linspace(*u, n_u + 1), np.linspace(*v, n_v + 1), indexing="ij")
    outer = ellipsoid_point(uu, vv, a, b_el, b_az)
    normal = outer / np.array([a**2, b_az**2, b_el**2])
    normal /= np.linalg.norm(normal, axis=-1, keepdims=True)
    return _thick_grid(outer, outer - t * normal).mesh()


def _thick_grid(outer: np.ndarray, inner: np.ndarray) -> _Builder:
    """Closed shell between two [nu+1, nv+1, 3] point grids, with rim strips along the boundary."""
    builder = _Builder()
    o = builder.add(outer)
    i = builder.add(inner)
    builder.quads(o[:-1, :-1], o[1:, :-1], o[1:, 1:], o[:-1, 1:])
    builder.quads(i[:-1, :-1], i[:-1, 1:], i[1:, 1:], i[1:, :-1])
    nu, nv = o.shape[0] - 1, o.shape[1] - 1
    loop = ([(k, 0) for k in range(nu)] + [(nu, k) for k in range(nv)]
            + [(k, nv) for k in range(nu, 0, -1)] + [(0, k) for k in range(nv, 0, -1)])
    ob = np.array([o[p] for p in loop])
    ib = np.array([i[p] for p in loop])
    builder.quads(np.roll(ob, -1), ob, ib, np.roll(ib, -1))
    return builder


# --------------------------------------------------------------------------------------------
# Collection cup, retention features and door (table 4.34, §4.3.2, §5.6)


def _semi_ellipse(a: float, b: float, y0: float, h: float, like: tuple[float, float] | None = None
                  ) -> np.ndarray:
    """Counter-clockwise outline: arc (a cos th, y0 + b sin th), th 0..pi, then the flat side.

    The vertex counts follow the semi-axes `like` (default (a, b)), so nested outlines match.
    """
    la, lb = like or (a, b)
    n_arc = max(8, math.ceil(math.pi * math.sqrt((la * la + lb * lb) / 2) / h))
    n_flat = max(2, math.ceil(2 * la / h))
    th = np.linspace(0, math.pi, n_arc + 1)
    arc = np.column_stack([a * np.cos(th), y0 + b * np.sin(th)])
    flat = np.column_stack([np.linspace(-a, a, n_flat + 1)[1:-1], np.full(n_flat - 1, y0)])
    return np.vstack([arc, flat])


def _cup_shell(a: float, b: float, height: float, t: float, h: float) -> trimesh.Trimesh:
    """Open-top semi-elliptical cup: outer outline (a, b), cavity outline (a - t, b - 2 t)."""
    outer = _semi_ellipse(a, b, 0.0, h)
    inner = _semi_ellipse(a - t, b - 2 * t, t, h, like=(a, b))
    centre = np.array([0.0, b / 3])
    builder = _Builder()
    n_out = max(1, math.ceil(height / h))
    n_in = max(1, math.ceil((height - t) / h))
    o = builder.add(np.stack([np.column_stack([outer, np.full(len(outer), z)])
                              for z in np.linspace(0, height, n_out + 1)]))
    i = builder.add(np.stack([np.column_stack([inner, np.full(len(inner), z)])
                              for z in np.linspace(height, t, n_in + 1)]))
    builder.loft(o)
    builder.loft(i)
    builder.quads(o[-1], np.roll(o[-1], -1), np.roll(i[0], -1), i[0])
    _cap(builder, o[0], outer, centre, 0.0, h, up=False, convex=True)
    _cap(builder, i[-1], inner, centre, t, h, up=True, convex=True)
    return builder.mesh()


def _plate(polygon: np.ndarray, thickness: float, origin, u_axis, v_axis, h: float
           ) -> trimesh.Trimesh:
    """Closed plate: convex polygon [n, 2] in (u, v) extruded by `thickness` along u x v."""
    u_axis, v_axis = np.asarray(u_axis, float), np.asarray(v_axis, float)
    w_axis = np.cross(u_axis, v_axis)
    mesh = _prism(_polyline(np.vstack([polygon, polygon[:1]]), h), polygon.mean(axis=0),
                  0.0, thickness, h).mesh()
    frame = np.eye(4)
    frame[:3, :3] = np.column_stack([u_axis, v_axis, w_axis])
    frame[:3, 3] = origin
    mesh.apply_transform(frame)
    return mesh


def _strip_polygon(s0: float, s1: float, half_width: Callable[[np.ndarray], np.ndarray],
                   h: float) -> np.ndarray:
    """Polygon {s0 <= s <= s1, |v| <= half_width(s)}, counter-clockwise in (s, v)."""
    s = np.linspace(s0, s1, max(2, math.ceil((s1 - s0) / h)) + 1)
    w = half_width(s)
    right = np.column_stack([s, -w])
    left = np.column_stack([s[::-1], w[::-1]])
    if w[-1] == 0.0:
        left = left[1:]
    return np.vstack([right, left])


def _cavity_half_width(y: np.ndarray, a_in: float, b_in: float, t: float) -> np.ndarray:
    """Half width (x) of the cup cavity at distance y from the outer flat wall (floored at 0)."""
    q = np.clip((y - t) / b_in, 0.0, 1.0)
    return a_in * np.sqrt(np.clip(1 - q * q, 0.0, None))


def _labyrinth_top_tilt(concept: int) -> float:
    """Upward tilt (rad) of labyrinth `concept`'s top barrier (``_labyrinth``)."""
    return math.radians(45 if concept >= 2 else 0)


def _labyrinth_bottom_lean(concept: int) -> float:
    """Lean (rad) towards the flat wall of labyrinth `concept`'s bottom barrier (``_labyrinth``)."""
    return math.radians(45 if concept == 3 else 0)


def _labyrinth_roots(b_in: float, height: float, t: float) -> tuple[np.ndarray, np.ndarray]:
    """(y, z) of the roots of ``_labyrinth``'s barriers: the top one on the flat wall's inner face
    at half the cup height, the bottom one on the floor a quarter of the cavity depth b out."""
    return np.array([t, 0.5 * height]), np.array([t + 0.25 * b_in, t])


def _labyrinth(concept: int, a_in: float, b_in: float, height: float, t: float,
               top_length: float, bottom_length: float, h: float) -> list[trimesh.Trimesh]:
    """Barrier plates of labyrinth concepts 1-3 (§4.3.2, figures 4.47-4.53; proportions assumed).

    Cup side section (y from the flat wall, z up): a top barrier cantilevered from the flat wall at
    z = 0.5 H, `top_length` long (horizontal in concept 1, tilted 45 deg up in 2 and 3 to widen the
    labyrinth inlet); a bottom barrier standing on the floor at y = 0.25 b, `bottom_length` long
    (upright in 1 and 2, leaning 45 deg towards the flat wall in 3 for a sharper trapping corner;
    the cup's defaults 0.35 b and 0.35 H, see ``collection_cup``); in 2 and 3 a
    45 deg chamfer plate across the lower corner at the curved (apex) side, legs 0.3 H, which
    reflects particles towards the labyrinth. Each plate spans the cavity width at its height and
    reaches half a wall thickness into the walls it stands on.
    """
    x_axis = np.array([1.0, 0.0, 0.0])
    plates = []

    def add(root, direction, length, into_root=True):
        # Roots and side edges reach t/2 into the walls, so no vertex lies on a wall surface.
        direction = np.asarray(direction, float) / np.linalg.norm(direction)
        origin = root - direction * t / 2 if into_root else root
        polygon = _strip_polygon(
            0.0, length + (t / 2 if into_root else 0.0),
            lambda s: _cavity_half_width(origin[1] + s * direction[1], a_in, b_in, t) + t / 2, h)
        plates.append(_plate(polygon, t, origin, direction, x_axis, h))

    top_root, bottom_root = _labyrinth_roots(b_in, height, t)
    tilt_top = _labyrinth_top_tilt(concept)
    add(np.array([0.0, *top_root]), [0, math.cos(tilt_top), math.sin(tilt_top)], top_length)
    lean = _labyrinth_bottom_lean(concept)
    add(np.array([0.0, *bottom_root]), [0, -math.sin(lean), math.cos(lean)], bottom_length)
    if concept >= 2:
        leg = 0.3 * height
        apex = t + b_in
        add(np.array([0.0, apex - leg, t]), [0, 1, 1], leg * math.sqrt(2), into_root=False)
    return plates


def _grid(a_in: float, b_in: float, height: float, t: float, pitch: float, bottom_gap: float,
          h: float) -> list[trimesh.Trimesh]:
    """Grid concept 4 (§4.3.2, figure 4.54): crossing vertical plates from the inlet down to
    `bottom_gap` above the floor, at `pitch` in x and y, each clipped to the cavity outline."""
    z0 = t + bottom_gap
    plates = []
    n_x = math.floor((a_in - pitch / 3) / pitch)
    for k in range(-n_x, n_x + 1):
        x = k * pitch
        depth = b_in * math.sqrt(1 - (x / a_in) ** 2) + t  # ends t/2 inside the walls
        rect = np.array([[t / 2, z0], [t / 2 + depth, z0], [t / 2 + depth, height],
                         [t / 2, height]])
        plates.append(_plate(rect, t, [x - t / 2, 0, 0], [0, 1, 0], [0, 0, 1], h))
    y = t + pitch
    while y < t + b_in - pitch / 3:
        half = float(_cavity_half_width(np.array([y]), a_in, b_in, t)[0]) + t / 2
        rect = np.array([[-half, z0], [half, z0], [half, height], [-half, height]])
        plates.append(_plate(rect, t, [0, y + t / 2, 0], [1, 0, 0], [0, 0, 1], h))
        y += pitch
    return plates


def _check_labyrinth(where: str, concept: int, top_fraction: float, bottom_fraction: float,
                     b_in: float, height: float, t: float) -> None:
    """InputError unless the plates of ``_labyrinth`` with these length fractions fit the cup
    apart: each fraction below 1, the top barrier's tip a wall thickness below the inlet, the
    bottom barrier's tip a wall thickness below the top barrier's root and clear of the flat wall
    (roots from ``_labyrinth_roots``)."""
    for key, fraction in (("labyrinth_top_length_fraction", top_fraction),
                          ("labyrinth_bottom_length_fraction", bottom_fraction)):
        if not fraction < 1.0:
            raise InputError(f"{where}.{key}", f"must be below 1, got {fraction}")
    (_, top_root_z), (bottom_root_y, bottom_root_z) = _labyrinth_roots(b_in, height, t)
    tilt = _labyrinth_top_tilt(concept)
    top_tip_z = top_root_z + top_fraction * b_in * math.sin(tilt)
    if top_tip_z > height - t:
        most = (height - t - top_root_z) / math.sin(tilt) / b_in
        raise InputError(f"{where}.labyrinth_top_length_fraction",
                         f"{top_fraction} puts the top barrier's tip {top_tip_z:.6g} m high, "
                         f"above the inlet less a wall ({height - t:.6g} m); at most "
                         f"{most:.4g} for labyrinth{concept}")
    lean = _labyrinth_bottom_lean(concept)
    bottom_length = bottom_fraction * height
    bottom_tip_z = bottom_root_z + bottom_length * math.cos(lean)
    bottom_tip_y = bottom_root_y - bottom_length * math.sin(lean)
    if bottom_tip_z > top_root_z - t or bottom_tip_y < 2 * t:
        most = min((top_root_z - t - bottom_root_z) / math.cos(lean),
                   (bottom_root_y - 2 * t) / math.sin(lean) if lean > 0 else math.inf) / height
        raise InputError(f"{where}.labyrinth_bottom_length_fraction",
                         f"{bottom_fraction} takes the bottom barrier's tip to within a wall of "
                         f"the top barrier's root or of the flat wall; at most {most:.4g} for "
                         f"labyrinth{concept}")


def collection_cup(*, retention: str = "none", length_m: float = 0.061, width_m: float = 0.095,
                   height_m: float = 0.037, wall_thickness_m: float = 0.001,
                   grid_pitch_m: float = 0.015, grid_bottom_gap_m: float = 0.010,
                   labyrinth_top_length_fraction: float = 0.35,
                   labyrinth_bottom_length_fraction: float = 0.35,
                   element_size_m: float = 0.001) -> trimesh.Trimesh:
    """Collection cup: open right semi-elliptical cylinder (table 4.34) with retention features.

    Outer size: length (max) 61 mm from the flat wall to the apex of the semi-ellipse, width
    (max) 95 mm across the flat wall, height 37 mm; the open top face is the inlet (closed by the
    door or the guide). `retention`: "none", "labyrinth1".."labyrinth3" (barrier plates, see
    ``_labyrinth``) or "grid" (concept 4, see ``_grid``). The dissertation gives no dimensions of
    the labyrinth plates: their lengths are assumed, the top barrier's as
    `labyrinth_top_length_fraction` of the cavity's depth b (flat wall to apex), the bottom
    barrier's as `labyrinth_bottom_length_fraction` of the cup's height H; they are parameters
    so that the studies can measure what the assumption does (docs/dual_rasp_studies.md).

    Frame: origin at the middle of the flat wall's lower outer edge; +x across the width, +y from
    the flat wall towards the apex, +z up from the outer bottom (z = 0) to the inlet (z = height).
    """
    where = "collection_cup"
    length = _positive(where, "length_m", length_m)
    width = _positive(where, "width_m", width_m)
    height = _positive(where, "height_m", height_m)
    t = _positive(where, "wall_thickness_m", wall_thickness_m)
    h = _positive(where, "element_size_m", element_size_m)
    if retention not in RETENTION_KINDS:
        close = difflib.get_close_matches(str(retention), RETENTION_KINDS, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        allowed = ", ".join(RETENTION_KINDS)
        raise InputError(f"{where}.retention",
                         f"{retention!r} is not allowed; allowed: {allowed}{hint}")
    if 4 * t >= min(length, width, height):
        raise InputError(f"{where}.wall_thickness_m",
                         f"must be below a quarter of the smallest outer size, got {t} m")
    parts = [_cup_shell(width / 2, length, height, t, h)]
    a_in, b_in = width / 2 - t, length - 2 * t
    top_fraction = _positive(where, "labyrinth_top_length_fraction",
                             labyrinth_top_length_fraction)
    bottom_fraction = _positive(where, "labyrinth_bottom_length_fraction",
                                labyrinth_bottom_length_fraction)
    if retention.startswith("labyrinth"):
        concept = int(retention[-1])
        _check_labyrinth(where, concept, top_fraction, bottom_fraction, b_in, height, t)
        parts += _labyrinth(concept, a_in, b_in, height, t, top_fraction * b_in,
                            bottom_fraction * height, h)
    elif retention == "grid":
        pitch = _positive(where, "grid_pitch_m", grid_pitch_m)
        gap = _positive(where, "grid_bottom_gap_m", grid_bottom_gap_m)
        if gap >= height - 2 * t:
            raise InputError(f"{where}.grid_bottom_gap_m",
                             f"must leave room for the grid below the inlet, got {gap} m")
        if pitch <= 2 * t:
            raise InputError(f"{where}.grid_pitch_m",
                             f"must exceed 2 walls ({2 * t} m), got {pitch}")
        parts += _grid(a_in, b_in, height, t, pitch, gap, h)
    return trimesh.util.concatenate(parts)


def cup_door(*, length_m: float = 0.061, width_m: float = 0.095, thickness_m: float = 0.001,
             element_size_m: float = 0.001) -> trimesh.Trimesh:
    """Door of the collection cup's inlet (§5.6, figure 5.20): a plate of the cup's outline.

    Frame: as the cup's (x across the width, y towards the apex), z = 0 is the face that seats on
    the rim, the plate occupies 0 <= z <= thickness; the hinge axis is the x axis.
    """
    where = "cup_door"
    length = _positive(where, "length_m", length_m)
    width = _positive(where, "width_m", width_m)
    t = _positive(where, "thickness_m", thickness_m)
    h = _positive(where, "element_size_m", element_size_m)
    outline = _semi_ellipse(width / 2, length, 0.0, h)
    return _prism(outline, np.array([0.0, length / 3]), 0.0, t, h).mesh()


# --------------------------------------------------------------------------------------------
# Ultrasonic curved scoop (table 4.38, §3.6)


def curved_scoop(*, length_m: float = 0.020, width_m: float = 0.008, height_m: float = 0.006,
                 bottom_radius_m: float = 0.100, wall_thickness_m: float = 0.0005,
                 element_size_m: float = 0.0005) -> trimesh.Trimesh:
    """Curved scoop 20 x 8 x 6 mm (table 4.38): curved bottom, two side walls, back wall.

    §3.6: the centre of the bottom curvature is on the axis of the mounting (wrist) joint, so the
    default bottom radius is the 10 cm scooping radius of table 4.38. The scoop is open at the
    front (leading, cutting edge) and at the top (towards the joint axis).

    Frame: origin on the joint axis = the bottom's centre of curvature; joint axis = +y; the
    scoop hangs below it, bottom outer face at radius `bottom_radius_m`, centred on -z; `length_m`
    is the arc length of the outer bottom, the open front at +x, the back wall at -x (a negative
    rotation about +y moves the scoop towards +x, front first). Width along y, height radial.

    One closed solid: the U channel (bottom and side walls) swept along the arc, ending in the
    back wall (full cross-section) over the last `wall_thickness_m` of the arc.
    """
    where = "curved_scoop"
    length = _positive(where, "length_m", length_m)
    width = _positive(where, "width_m", width_m)
    height = _positive(where, "height_m", height_m)
    radius = _positive(where, "bottom_radius_m", bottom_radius_m)
    t = _positive(where, "wall_thickness_m", wall_thickness_m)
    h = _positive(where, "element_size_m", element_size_m)
    if 2 * t >= min(width, height, length):
        raise InputError(f"{where}.wall_thickness_m",
                         f"must be below half the smallest size, got {t} m")
    if height >= radius or length >= math.pi * radius:
        raise InputError(f"{where}.bottom_radius_m",
                         f"must exceed the height and length / pi, got {radius} m")
    w = width / 2
    r_top = radius - height
    # Profiles in (y, r): A = outer boundary from the right post top round the outside to the
    # left post top; I = cavity side of the U (left post top -> floor -> right post top); T = top
    # of the back wall between the post tops. U channel loop = A + I, back wall loop = A + T.
    path_a = _polyline(np.array([[w - t, r_top], [w, r_top], [w, radius], [-w, radius],
                                 [-w, r_top], [-w + t, r_top]]), h)
    path_a = np.vstack([path_a, [[-w + t, r_top]]])
    path_i = _polyline(np.array([[-w + t, r_top], [-w + t, radius - t], [w - t, radius - t],
                                 [w - t, r_top]]), h)[1:]
    path_t = _polyline(np.array([[-w + t, r_top], [w - t, r_top]]), h)[1:]
    span = length / radius
    th_back = span / 2 - t / radius
    n_u = max(1, math.ceil((th_back + span / 2) * radius / h))
    n_b = max(1, math.ceil(t / h))
    builder = _Builder()

    def ring(profile, angle):
        y, r = profile[:, 0], profile[:, 1]
        return np.column_stack([-r * math.sin(angle), y, -r * math.cos(angle)])

    u_angles = np.linspace(-span / 2, th_back, n_u + 1)
    b_angles = np.linspace(th_back, span / 2, n_b + 1)
    a_idx = builder.add(np.stack([ring(path_a, th) for th in u_angles[:-1]] + [
        ring(path_a, th) for th in b_angles]))            # rings 0..n_u-1 (U), n_u.. (back)
    i_idx = builder.add(np.stack([ring(path_i, th) for th in u_angles]))
    t_idx = builder.add(np.stack([ring(path_t, th) for th in b_angles]))
    u_rings = np.concatenate([a_idx[: n_u + 1], i_idx], axis=1)
    b_rings = np.concatenate([a_idx[n_u:], t_idx], axis=1)
    builder.loft(u_rings)
    builder.loft(b_rings)
    u_loop = np.vstack([path_a, path_i])
    b_loop = np.vstack([path_a, path_t])
    builder.tri_matching(u_rings[0][_ear_clip_any(u_loop)])
    builder.tri_matching(b_rings[-1][_ear_clip_any(b_loop)])
    face_loop = np.vstack([path_a[-1:], path_i, path_a[:1], path_t[::-1]])
    face_idx = np.concatenate([a_idx[n_u, -1:], i_idx[-1], a_idx[n_u, :1], t_idx[0][::-1]])
    builder.tri_matching(face_idx[_ear_clip_any(face_loop)])
    return builder.mesh()


def _ear_clip_any(polygon: np.ndarray) -> np.ndarray:
    """Ear-clipped triangles of a simple polygon of either orientation (indices into it)."""
    if _signed_area(polygon) >= 0:
        return _ear_clip(polygon)
    n = len(polygon)
    return (n - 1 - _ear_clip(polygon[::-1]))[:, ::-1]


def _signed_area(polygon: np.ndarray) -> float:
    x, y = polygon[:, 0], polygon[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def _ear_clip(polygon: np.ndarray) -> np.ndarray:
    """Triangles [n - 2, 3] (counter-clockwise) of a simple counter-clockwise polygon [n, 2]."""
    remaining = list(range(len(polygon)))
    triangles = []
    scale = float(np.ptp(polygon, axis=0).max()) ** 2

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    while len(remaining) > 3:
        for k in range(len(remaining)):
            i, j, m = remaining[k - 1], remaining[k], remaining[(k + 1) % len(remaining)]
            a, b, c = polygon[i], polygon[j], polygon[m]
            if cross(a, b, c) <= 1e-12 * scale:
                continue
            others = [polygon[q] for q in remaining if q not in (i, j, m)]
            if any(min(cross(a, b, p), cross(b, c, p), cross(c, a, p)) >= -1e-12 * scale
                   for p in others):
                continue
            triangles.append((i, j, m))
            remaining.pop(k)
            break
        else:
            raise RuntimeError("ear clipping found no ear: polygon is not simple")
    triangles.append(tuple(remaining))
    return np.array(triangles)


# --------------------------------------------------------------------------------------------
# Lander deck (§2.1.2)


def lander_deck(*, n_sides: int = 6, circumradius_m: float = 1.0, thickness_m: float = 0.4,
                element_size_m: float = 1.0) -> trimesh.Trimesh:
    """Regular polygonal prism of the lander body (hexagon for 3 legs, octagon for 4, §2.1.2).

    Frame: axis +z, bottom face at z = 0; a vertex at angle 0 from +x (the legs start at the
    vertices at the footpad angles of ``twin.mistral.footpad_positions_m``).
    """
    where = "lander_deck"
    if not isinstance(n_sides, numbers.Integral) or isinstance(n_sides, bool) or n_sides < 3:
        raise InputError(f"{where}.n_sides", f"must be an integer >= 3, got {n_sides!r}")
    radius = _positive(where, "circumradius_m", circumradius_m)
    thickness = _positive(where, "thickness_m", thickness_m)
    h = _positive(where, "element_size_m", element_size_m)
    angles = 2 * np.pi * np.arange(n_sides) / n_sides
    corners = radius * np.column_stack([np.cos(angles), np.sin(angles)])
    outline = _polyline(np.vstack([corners, corners[:1]]), h)
    return _prism(outline, np.zeros(2), 0.0, thickness, h).mesh()


# --------------------------------------------------------------------------------------------

PARTS: dict[str, Callable[..., trimesh.Trimesh]] = {
    "dual_rasp_cutter": dual_rasp_cutter,
    "ellipsoidal_guide": ellipsoidal_guide,
    "collection_cup": collection_cup,
    "cup_door": cup_door,
    "curved_scoop": curved_scoop,
    "lander_deck": lander_deck,
}


def build(part: str, params: dict | None = None, path: str = "geometry") -> trimesh.Trimesh:
    """Build a named part from a parameter mapping (a scenario block); bad names -> InputError."""
    if part not in PARTS:
        close = difflib.get_close_matches(str(part), PARTS, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise InputError(f"{path}.part", f"unknown part {part!r}; known: {', '.join(PARTS)}{hint}")
    params = dict(params or {})
    allowed = inspect.signature(PARTS[part]).parameters
    for key in params:
        if key not in allowed:
            close = difflib.get_close_matches(key, allowed, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise InputError(f"{path}.{key}", f"unknown parameter of {part}{hint}")
    try:
        return PARTS[part](**params)
    except InputError as exc:
        raise InputError(f"{path}.{exc.path.split('.', 1)[-1]}", exc.message) from None
