"""Parametric tool meshes: closed forms, closedness, outward normals, tooth count, bad input."""

import math
from pathlib import Path

import numpy as np
import pytest
import trimesh

from dem import geometry
from dem.errors import InputError


def chord_deficit(h: float, radius: float) -> float:
    """Upper bound of the relative area lost by chords of length <= h on a circle of `radius`.

    A chord spanning angle d cuts (r²/2)(d - sin d) from a sector of area (r²/2) d, so the
    relative loss is 1 - sin(d)/d <= d²/6 with d = h / r (d grows with h).
    """
    d = h / radius
    return 1 - math.sin(d) / d


def assert_closed_outward(mesh: trimesh.Trimesh) -> None:
    # Watertight + consistent winding + positive volume of every component = outward normals.
    assert mesh.is_watertight and mesh.is_winding_consistent
    for part in mesh.split(only_watertight=False):
        assert part.volume > 0


@pytest.mark.parametrize("part", sorted(geometry.PARTS))
def test_every_part_is_closed_with_outward_normals(part):
    size = 0.1 if part == "lander_deck" else 0.003  # a 1 m deck needs no 3 mm triangles
    assert_closed_outward(geometry.build(part, {"element_size_m": size}))


@pytest.mark.parametrize("retention", geometry.RETENTION_KINDS)
def test_cup_variants_are_closed_and_inside_the_cup(retention):
    mesh = geometry.collection_cup(retention=retention, element_size_m=0.003)
    assert_closed_outward(mesh)
    expected_bodies = {"none": 1, "labyrinth1": 3, "labyrinth2": 4, "labyrinth3": 4}
    if retention in expected_bodies:
        assert mesh.body_count == expected_bodies[retention]
    else:
        assert mesh.body_count > 5  # shell + crossing plates at 15 mm pitch
    # Features stay within the cup's outer box (1e-9 m: rounding only).
    np.testing.assert_allclose(mesh.bounds, [[-0.0475, 0, 0], [0.0475, 0.061, 0.037]], atol=1e-9)


def _labyrinth_plate_tops_m(**params) -> list[float]:
    """Highest z (m) of each labyrinth plate of a labyrinth-3 cup, the shell left out."""
    mesh = geometry.collection_cup(retention="labyrinth3", element_size_m=0.003, **params)
    plates = sorted(mesh.split(only_watertight=False), key=lambda part: part.volume)[:-1]
    return sorted(float(part.bounds[1, 2]) for part in plates)


def test_labyrinth_plate_lengths_move_the_plate_tips_as_asked():
    # Plates of _labyrinth, cup of table 4.34 (b = 59 mm cavity depth, H = 37 mm): the bottom
    # barrier's tip (leaning 45 deg, t + 0.35 H cos 45 deg = 10.2 mm) is the lowest, the
    # chamfer's top (t + 0.3 H = 12.1 mm) next, the top barrier's (tilted 45 deg up) highest.
    # Lengthening a plate by d moves its tip up by d sin 45 deg (= d cos 45 deg); the plates'
    # thickness adds the same to both lengths, so the shift is exact to rounding.
    b, height = 0.061 - 0.002, 0.037
    bottom, chamfer, top = _labyrinth_plate_tops_m()
    _, _, longer_top = _labyrinth_plate_tops_m(labyrinth_top_length_fraction=0.40)
    assert longer_top - top == pytest.approx(0.05 * b * math.sqrt(0.5), abs=1e-12)
    shorter_bottom, chamfer_2, top_2 = _labyrinth_plate_tops_m(
        labyrinth_bottom_length_fraction=0.30)
    assert shorter_bottom - bottom == pytest.approx(-0.05 * height * math.sqrt(0.5), abs=1e-12)
    assert (chamfer_2, top_2) == (chamfer, top)  # the other plates stay


@pytest.mark.parametrize("retention, key, allowed, refused", [
    # closed-form limits (collection_cup's _check_labyrinth), table 4.34 cup, t = 1 mm:
    # top tip <= H - t: (H/2 - t) / (b sin 45 deg) = 0.4195 for concepts 2-3;
    # bottom tip a wall below the top's root: (H/2 - 2 t) / H = 0.4459 upright (1-2);
    # leaning (3) clear of the flat wall first: (b/4 - t) / (H sin 45 deg) = 0.5256
    ("labyrinth3", "labyrinth_top_length_fraction", 0.419, 0.420),
    ("labyrinth1", "labyrinth_top_length_fraction", 0.999, 1.0),
    ("labyrinth2", "labyrinth_bottom_length_fraction", 0.445, 0.446),
    ("labyrinth3", "labyrinth_bottom_length_fraction", 0.525, 0.526),
    ("labyrinth3", "labyrinth_bottom_length_fraction", 0.001, 0.0),
])
def test_labyrinth_plates_are_refused_where_they_would_leave_the_cup(retention, key, allowed,
                                                                     refused):
    mesh = geometry.collection_cup(retention=retention, element_size_m=0.003, **{key: allowed})
    assert_closed_outward(mesh)
    assert mesh.body_count == {"labyrinth1": 3, "labyrinth2": 4, "labyrinth3": 4}[retention]
    np.testing.assert_allclose(mesh.bounds, [[-0.0475, 0, 0], [0.0475, 0.061, 0.037]], atol=1e-9)
    with pytest.raises(InputError) as err:
        geometry.build("collection_cup", {"retention": retention, key: refused}, path="cup")
    assert err.value.path == f"cup.{key}"


def test_cutter_volume_matches_core_plus_teeth():
    params = dict(core_diameter_m=0.007, n_teeth=6, tooth_length_m=0.003, tooth_thickness_m=0.001)
    area = geometry.cutter_cross_section_area_m2(**params)
    # Closed form by hand: disc + 6 teeth (1 x 3 mm plus the sliver between chord and arc).
    assert area == pytest.approx(math.pi * 3.5e-3**2 + 6 * 3e-6, rel=2e-3)
    for h in (0.001, 0.0002):
        mesh = geometry.dual_rasp_cutter(length_m=0.030, element_size_m=h, **params)
        exact = area * 0.030
        # Only the core arcs are chorded: the loss is at most the chord deficit of the core disc.
        allowed = math.pi * 3.5e-3**2 * 0.030 * chord_deficit(h, 3.5e-3)
        assert exact - allowed - 1e-15 <= mesh.volume <= exact + 1e-15


@pytest.mark.parametrize("n_teeth", [2, 4, 6])
def test_cutter_tooth_count_and_outer_diameter(n_teeth):
    mesh = geometry.dual_rasp_cutter(n_teeth=n_teeth, outer_diameter_m=0.013, element_size_m=0.001)
    segments = trimesh.intersections.mesh_plane(mesh, [0, 0, 1], [0, 0, 0.015])[:, :, :2]
    phi = np.linspace(0, 2 * np.pi, 1440, endpoint=False)
    d = np.column_stack([np.cos(phi), np.sin(phi)])
    p, q = segments[:, 0], segments[:, 1]
    e = q - p
    # Ray from the axis at angle phi hits segment p + s e at distance r: solve r d = p + s e.
    det = d[:, None, 0] * (-e[None, :, 1]) - d[:, None, 1] * (-e[None, :, 0])
    with np.errstate(divide="ignore", invalid="ignore"):
        r = (p[None, :, 0] * (-e[None, :, 1]) - p[None, :, 1] * (-e[None, :, 0])) / det
        s = (d[:, None, 0] * p[None, :, 1] - d[:, None, 1] * p[None, :, 0]) / det
    hit = (s >= 0) & (s <= 1) & (r > 0)
    reach = np.where(hit, r, 0).max(axis=1)
    in_tooth = reach > 0.0035 + 0.0015  # beyond the core, half way up a tooth
    starts = np.count_nonzero(in_tooth & ~np.roll(in_tooth, 1))
    assert starts == n_teeth
    # Flat tooth tips at the outer radius: max projection on the tooth directions = 6.5 mm.
    angles = 2 * np.pi * np.arange(n_teeth) / n_teeth
    proj = mesh.vertices[:, :2] @ np.array([np.cos(angles), np.sin(angles)])
    assert proj.max() == pytest.approx(0.0065, abs=1e-12)
    assert mesh.bounds[0, 2] == 0 and mesh.bounds[1, 2] == pytest.approx(0.030, abs=1e-15)


def test_guide_lies_on_the_ellipsoid_with_uniform_thickness():
    a, b_el, b_az, t = 0.108, 0.068, 0.050, 0.001
    mesh = geometry.ellipsoidal_guide(element_size_m=0.002)
    v = mesh.vertices
    level = (v[:, 0] / a) ** 2 + (v[:, 1] / b_az) ** 2 + (v[:, 2] / b_el) ** 2
    outer = np.abs(level - 1) < 1e-12
    assert outer.sum() == len(v) // 2  # half the vertices on the ellipsoid, half offset inwards
    # Extent along the major axis: a cos(u) at the patch edges u = 15, 141 deg (grid hits them);
    # the upper half (v 0-180 deg): the rim lies in the azimuth plane z = 0.
    assert mesh.bounds[1, 0] == pytest.approx(a * math.cos(math.radians(15)), abs=1e-12)
    assert mesh.bounds[0, 0] == pytest.approx(a * math.cos(math.radians(141)), abs=1e-12)
    assert v[outer, 2].min() == pytest.approx(0.0, abs=1e-12)
    # Volume = area x thickness up to the Steiner term t·H (H <= 1/23 mm curvature: < 3 %),
    # area from a numerical surface integral of |r_u x r_v|.
    from scipy import integrate

    def element(u, v):
        ru = np.array([-a * np.sin(u), b_az * np.cos(u) * np.cos(v), b_el * np.cos(u) * np.sin(v)])
        rv = np.array([0, -b_az * np.sin(u) * np.sin(v), b_el * np.sin(u) * np.cos(v)])
        return np.linalg.norm(np.cross(ru, rv))

    area, _ = integrate.dblquad(element, 0.0, math.pi,
                                math.radians(15), math.radians(141), epsabs=1e-10)
    outer_area = mesh.area_faces[np.all(outer[mesh.faces], axis=1)].sum()
    assert outer_area == pytest.approx(area, rel=1e-3)  # chords of 2 mm on radii >= 23 mm
    assert mesh.volume == pytest.approx(area * t, rel=0.03)


def test_cup_and_door_volumes_match_closed_forms():
    a, b, height, t, h = 0.0475, 0.061, 0.037, 0.001, 0.002
    cup = geometry.collection_cup(element_size_m=h)
    outer = math.pi * a * b / 2 * height
    cavity = math.pi * (a - t) * (b - 2 * t) / 2 * (height - t)
    # Each semi-ellipse loses at most the chord deficit (affine image of a circle of radius a).
    eps = chord_deficit(h, min(a, b) - 2 * t)
    assert abs(cup.volume - (outer - cavity)) <= (outer + cavity) * eps
    door = geometry.cup_door(element_size_m=h)
    assert door.volume == pytest.approx(math.pi * a * b / 2 * t, rel=eps)
    # Door caps: face normals point away from the plate's mid-plane (outward, no folded cap).
    n, c = door.face_normals, door.triangles_center
    cap = np.abs(n[:, 2]) > 0.5
    assert np.all(np.sign(n[cap, 2]) == np.sign(c[cap, 2] - t / 2))


def test_scoop_size_and_volume():
    length, width, height, radius, t, h = 0.020, 0.008, 0.006, 0.100, 0.0005, 0.0005
    mesh = geometry.curved_scoop()
    r = np.hypot(mesh.vertices[:, 0], mesh.vertices[:, 2])
    assert r.max() == pytest.approx(radius, abs=1e-12)
    assert r.min() == pytest.approx(radius - height, abs=1e-12)
    assert mesh.extents[1] == pytest.approx(width, abs=1e-15)
    span = np.ptp(np.arctan2(-mesh.vertices[:, 0], -mesh.vertices[:, 2]))
    assert span * radius == pytest.approx(length, rel=1e-12)
    # Pappus: swept area x centroid radius x angle; chords of h on radius >= 94 mm (< 5e-6).
    u_area = width * t + 2 * (height - t) * t
    u_moment = width * t * (radius - t / 2) + 2 * (height - t) * t * (radius - t - (height - t) / 2)
    back_moment = width * height * (radius - height / 2)
    expected = u_moment * (length - t) / radius + back_moment * t / radius
    assert u_area > 0 and mesh.volume == pytest.approx(expected, rel=1e-5)


@pytest.mark.parametrize(
    "part, params, key",
    [
        ("dual_rasp_cutter", {"n_teeth": 0}, "n_teeth"),
        ("dual_rasp_cutter", {"core_diameter_m": -1}, "core_diameter_m"),
        ("dual_rasp_cutter", {"tooth_length_m": 0.003, "outer_diameter_m": 0.02},
         "outer_diameter_m"),
        ("dual_rasp_cutter", {"n_teeth": 40}, "n_teeth"),
        ("ellipsoidal_guide", {"semi_major_axis_m": 0.01}, "semi_major_axis_m"),
        ("ellipsoidal_guide", {"polar_start_deg": 0}, "polar_start_deg"),
        ("collection_cup", {"retention": "labyrinth"}, "retention"),
        ("collection_cup", {"retention": "grid", "grid_bottom_gap_m": 0.05}, "grid_bottom_gap_m"),
        ("collection_cup", {"retention": "labyrinth2", "labyrinth_top_length_fraction": "0.3"},
         "labyrinth_top_length_fraction"),
        ("collection_cup", {"retention": "labyrinth1",
                            "labyrinth_bottom_length_fraction": float("nan")},
         "labyrinth_bottom_length_fraction"),
        ("curved_scoop", {"element_size_m": 0}, "element_size_m"),
        ("curved_scoop", {"length_m": float("inf")}, "length_m"),
        ("cup_door", {"width_m": float("nan")}, "width_m"),
        ("cup_door", {"thikness_m": 0.001}, "thikness_m"),
    ],
)
def test_bad_parameters_name_the_key(part, params, key):
    with pytest.raises(InputError) as err:
        geometry.build(part, params, path="twin.tools.0")
    assert err.value.path == f"twin.tools.0.{key}"


def test_unknown_part_suggests_a_close_match():
    with pytest.raises(InputError, match="collection_cup"):
        geometry.build("colection_cup")


def test_scoop_is_open_at_plus_x_where_the_models_tip_site_is():
    # The documented frame (open front at +x, back wall at -x) must match the mesh: faces across
    # the channel's cross-section (inside the side walls, between floor and top) can only belong
    # to the back wall. The MJCF's front-edge site must sit at the open end.
    import mujoco

    scoop = geometry.curved_scoop()
    centre = scoop.triangles_center
    radial = np.hypot(centre[:, 0], centre[:, 2])
    across = (np.abs(centre[:, 1]) < 0.003) & (radial > 0.095) & (radial < 0.099)
    assert across.any() and (centre[across, 0] < 0).all()
    xml = Path(__file__).resolve().parents[1] / "models/ultrasonic_scoop/ultrasonic_scoop.xml"
    model = mujoco.MjModel.from_xml_path(str(xml))
    assert model.site("scoop_tip_site").pos[0] > 0
