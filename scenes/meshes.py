"""Procedural, seeded low-poly meshes for the world's clutter, and their MuJoCo instancing.

Every builder returns a ``list[MeshPart]``: one plain :class:`trimesh.Trimesh` per material,
in the object's *local frame* (metres; origin at the ground contact point, +z up, the
footprint centred on the origin; for buildings and vehicles the length runs along +x). The
meshes are closed solids with outward winding, so a second renderer (pyrender) can reuse
them unchanged.

Face budgets (the CPU renderer, Mesa llvmpipe, must draw hundreds of these at >= 10 frames/s):

============  ===============================================  =========
builder       parts                                            faces
============  ===============================================  =========
conifer       trunk (8-gon cylinder) + 2-3 cones (12-gon)      <= 104
broadleaf     trunk (8-gon cylinder) + lumpy icosphere crown   112
shrub         lumpy flattened icosphere                        80
building      walls (box) + gabled roof prism                  20
road vehicle  body (2 boxes) + glass (frustum) + 4 wheels      200
============  ===============================================  =========

A tree is therefore well under 300 faces; 500 trees are about 55 000 triangles.

MuJoCo glue: :func:`add_mesh_parts` adds each part once as a mesh asset and
:func:`add_mesh_instance` places one geom per part at a position and yaw; one asset can be
instanced any number of times. :class:`MeshLibrary` builds a small set of seeded variants per
kind once and instances them. Clutter geoms are visual and ray-cast only: ``contype = 0`` and
``conaffinity = 0`` (no collisions).

Frames after compilation: MuJoCo 4 moves each mesh's vertices into the mesh's inertial frame
(centre of mass, principal axes), stored as ``model.mesh_pos`` / ``model.mesh_quat``, and
compensates by composing that offset into the compiled ``model.geom_pos`` / ``geom_quat``. The
rendered and ray-cast surface is therefore exactly the local-frame mesh placed at the requested
``pos`` and yaw (tested with ``mj_ray``), but the compiled ``geom_pos`` is *not* the requested
``pos``: code that moves a clutter geom at run time must keep the mesh offset. The clutter
meshes use ``mjMESH_INERTIA_SHELL`` (mass on the surface): it needs no closed volume and no
particular orientation, so thin or open parts never fail compilation with "mesh volume is too
small / negative" (clutter mass is irrelevant: it never moves or collides).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import mujoco
import numpy as np
import trimesh

from scenes._validation import positive

MATERIAL_KEYS: tuple[str, ...] = (
    "bark",
    "foliage",
    "foliage_dry",
    "foliage_autumn",
    "wall",
    "roof",
    "roof_red",
    "roof_metal",
    "asphalt",
    "car_body",
    "car_body_orange",
    "glass",
    "tyre",
)
"""The material vocabulary of :attr:`MeshPart.material` (mapped to material assets by callers)."""

CLUTTER_KINDS: tuple[str, ...] = ("conifer", "broadleaf", "shrub", "building", "vehicle")
"""The kinds a :class:`MeshLibrary` holds."""

# Flat default colours (linear RGBA) for add_default_materials; scenes may bring their own.
_DEFAULT_RGBA: dict[str, tuple[float, float, float, float]] = {
    "bark": (0.30, 0.22, 0.15, 1.0),
    "foliage": (0.16, 0.33, 0.12, 1.0),
    "foliage_dry": (0.55, 0.50, 0.28, 1.0),
    "foliage_autumn": (0.70, 0.38, 0.10, 1.0),
    "wall": (0.78, 0.75, 0.68, 1.0),
    "roof": (0.35, 0.33, 0.32, 1.0),
    "roof_red": (0.55, 0.18, 0.12, 1.0),
    "roof_metal": (0.62, 0.64, 0.66, 1.0),
    "asphalt": (0.18, 0.18, 0.19, 1.0),
    "car_body": (0.20, 0.28, 0.45, 1.0),
    "car_body_orange": (0.90, 0.42, 0.08, 1.0),
    "glass": (0.10, 0.13, 0.16, 1.0),
    "tyre": (0.05, 0.05, 0.05, 1.0),
}

_TRUNK_SECTIONS = 8  # polygon sides of a trunk cylinder
_CONE_SECTIONS = 12  # polygon sides of a conifer cone
_WHEEL_SECTIONS = 10  # polygon sides of a wheel cylinder
_ICO_SUBDIVISIONS = 1  # icosphere subdivisions for crowns and shrubs (80 faces)

_CONE_RIM_JITTER = 0.06  # relative radial jitter of a cone's rim vertices
_CROWN_LUMP = 0.14  # relative radial noise amplitude of a broadleaf crown
_SHRUB_LUMP = 0.18  # relative radial noise amplitude of a shrub
_TRUNK_RADIUS_PER_HEIGHT = 0.022  # trunk radius per metre of tree height
_TRUNK_MIN_RADIUS_M = 0.04
_TRUNK_MAX_RADIUS_PER_CROWN = 0.25  # trunk radius at most this fraction of the crown radius

_CAR_WHEEL_RADIUS_PER_HEIGHT = 0.21  # wheel radius per metre of vehicle height
_CAR_WHEEL_RADIUS_PER_LENGTH = 0.09  # ... but at most this per metre of vehicle length
_CAR_WHEEL_WIDTH_PER_WIDTH = 0.12  # tyre width per metre of vehicle width
_CAR_BELT_PER_HEIGHT = 0.60  # top of the lower body box, fraction of the height
_CAR_ROOF_PER_HEIGHT = 0.06  # roof slab thickness, fraction of the height
_CAR_SIDE_INSET_M = 0.02  # body sides sit this far inside the tyres' outer faces

# Size ranges of MeshLibrary variants (metres, degrees).
_CONIFER_HEIGHT_M = (8.0, 20.0)
_CONIFER_CROWN_PER_HEIGHT = (0.18, 0.28)
_BROADLEAF_HEIGHT_M = (6.0, 15.0)
_BROADLEAF_CROWN_PER_HEIGHT = (0.28, 0.42)
_SHRUB_HEIGHT_M = (0.6, 1.8)
_SHRUB_RADIUS_PER_HEIGHT = (0.6, 1.4)
_BUILDING_LENGTH_M = (8.0, 18.0)
_BUILDING_WIDTH_M = (6.0, 10.0)
_BUILDING_WALL_M = (2.7, 5.5)
_BUILDING_PITCH_DEG = (18.0, 40.0)
_VEHICLE_PRESETS_M = ((4.5, 1.8, 1.5), (4.8, 1.95, 1.8), (5.3, 2.0, 2.2))  # (length, width, height)
_DEFAULT_VARIANTS: dict[str, int] = {
    "conifer": 6,
    "broadleaf": 6,
    "shrub": 4,
    "building": 3,
    "vehicle": 3,
}


@dataclass(frozen=True, eq=False)
class MeshPart:
    """One single-material mesh of an object, in the object's local frame.

    Attributes:
        name: part name, unique within its object (``"trunk"``, ``"roof"``, ...).
        mesh: the geometry, metres, local frame (module docstring).
        material: one of :data:`MATERIAL_KEYS`.
    """

    name: str
    mesh: trimesh.Trimesh
    material: str

    def __post_init__(self) -> None:
        if not self.name:
            raise ValueError("MeshPart.name must be a non-empty string")
        _check_material(self.material, "MeshPart.material")


@dataclass(frozen=True, eq=False)
class MeshVariant:
    """One seeded variant held by a :class:`MeshLibrary`.

    Attributes:
        kind: one of :data:`CLUTTER_KINDS`.
        index: variant index within its kind.
        parts: the local-frame parts.
        mesh_names: the mesh asset name of each part in the spec.
        height_m: top of the object above its ground contact point, metres.
        footprint_radius_m: largest horizontal distance of a vertex from the local origin,
            metres (a yaw-independent clearance radius for placement).
    """

    kind: str
    index: int
    parts: tuple[MeshPart, ...]
    mesh_names: tuple[str, ...]
    height_m: float
    footprint_radius_m: float


def _check_material(key: str, what: str) -> None:
    if key not in MATERIAL_KEYS:
        raise ValueError(f"{what}: unknown material key {key!r}; known: {', '.join(MATERIAL_KEYS)}")


def _positive(name: str, value: float) -> float:
    return positive(name, value, ValueError)


# ---------------------------------------------------------------------------------------------
# Primitive solids (outward winding, watertight)
# ---------------------------------------------------------------------------------------------


def _ring(
    radius: float | np.ndarray, z: float, sections: int, phase_rad: float = 0.0
) -> np.ndarray:
    """(sections, 3) counter-clockwise (seen from +z) polygon of radius ``radius`` at ``z``."""
    theta = phase_rad + 2.0 * np.pi * np.arange(sections) / sections
    r = np.broadcast_to(np.asarray(radius, dtype=np.float64), theta.shape)
    return np.column_stack([r * np.cos(theta), r * np.sin(theta), np.full(sections, z)])


def _loft(rings: Sequence[np.ndarray], apex: np.ndarray | None = None) -> trimesh.Trimesh:
    """Closed solid through counter-clockwise rings stacked bottom to top.

    The bottom ring is capped by a fan around its centroid; the top ring by a fan around its
    centroid or, where ``apex`` is given, by a fan up to ``apex`` (a cone).
    """
    n = len(rings[0])
    verts = [np.asarray(r, dtype=np.float64) for r in rings]
    faces: list[np.ndarray] = []
    i = np.arange(n)
    j = (i + 1) % n
    for k in range(len(rings) - 1):
        a, b = k * n, (k + 1) * n
        faces.append(np.column_stack([a + i, a + j, b + j]))
        faces.append(np.column_stack([a + i, b + j, b + i]))
    base = len(rings) * n
    bottom_centre = base
    verts.append(verts[0].mean(axis=0, keepdims=True))
    faces.append(np.column_stack([np.full(n, bottom_centre), j, i]))
    top = (len(rings) - 1) * n
    verts.append(
        verts[-2].mean(axis=0, keepdims=True) if apex is None else np.reshape(apex, (1, 3))
    )
    faces.append(np.column_stack([top + i, top + j, np.full(n, base + 1)]))
    return trimesh.Trimesh(np.vstack(verts), np.vstack(faces), process=False)


def _cylinder(
    radius: float, z0: float, z1: float, sections: int, phase_rad: float = 0.0
) -> trimesh.Trimesh:
    return _loft([_ring(radius, z0, sections, phase_rad), _ring(radius, z1, sections, phase_rad)])


def _box(lo: Sequence[float], hi: Sequence[float]) -> trimesh.Trimesh:
    lo_a, hi_a = np.asarray(lo, np.float64), np.asarray(hi, np.float64)
    box = trimesh.creation.box(extents=hi_a - lo_a)
    box.apply_translation(0.5 * (lo_a + hi_a))
    return box


def _rect_frustum(
    bottom_xy: tuple[float, float],
    top_xy: tuple[float, float],
    z0: float,
    z1: float,
    x_centre_m: float = 0.0,
) -> trimesh.Trimesh:
    """Closed frustum between an axis-aligned bottom and top rectangle (half-sizes x, y)."""

    def rect(hx: float, hy: float, z: float) -> np.ndarray:
        return np.array(
            [
                [x_centre_m - hx, -hy, z],
                [x_centre_m + hx, -hy, z],
                [x_centre_m + hx, hy, z],
                [x_centre_m - hx, hy, z],
            ]
        )

    return _loft([rect(*bottom_xy, z0), rect(*top_xy, z1)])


def _lumpy_sphere(rng: np.random.Generator, amplitude: float) -> trimesh.Trimesh:
    """Unit icosphere with smooth seeded radial noise of relative ``amplitude``."""
    sphere = trimesh.creation.icosphere(subdivisions=_ICO_SUBDIVISIONS, radius=1.0)
    noise = rng.uniform(-1.0, 1.0, len(sphere.vertices))
    # One neighbour-averaging pass turns per-vertex spikes into lumps.
    smooth = np.array(
        [0.5 * noise[v] + 0.5 * noise[nb].mean() for v, nb in enumerate(sphere.vertex_neighbors)]
    )
    smooth *= amplitude / max(float(np.abs(smooth).max()), 1e-12)
    verts = sphere.vertices * (1.0 + smooth)[:, None]
    return trimesh.Trimesh(verts, sphere.faces.copy(), process=False)


def _fit(mesh: trimesh.Trimesh, radius_m: float, z_bottom_m: float, z_top_m: float) -> None:
    """Scale ``mesh`` in place: horizontal reach from the z axis ``radius_m``, z span as given."""
    v = mesh.vertices.copy()
    reach = float(np.hypot(v[:, 0], v[:, 1]).max())
    v[:, :2] *= radius_m / reach
    z_lo, z_hi = float(v[:, 2].min()), float(v[:, 2].max())
    v[:, 2] = z_bottom_m + (v[:, 2] - z_lo) * (z_top_m - z_bottom_m) / (z_hi - z_lo)
    mesh.vertices = v


def _trunk_radius(height_m: float, crown_radius_m: float) -> float:
    r = max(_TRUNK_RADIUS_PER_HEIGHT * height_m, _TRUNK_MIN_RADIUS_M)
    return min(r, _TRUNK_MAX_RADIUS_PER_CROWN * crown_radius_m)


# ---------------------------------------------------------------------------------------------
# Builders
# ---------------------------------------------------------------------------------------------


def conifer(height_m: float, crown_radius_m: float, rng: np.random.Generator) -> list[MeshPart]:
    """A conifer: a bark trunk and 2-3 stacked, slightly jittered foliage cones.

    At most 104 faces (8-gon trunk 32, cones 24 each). Local frame as in the module
    docstring: the trunk base is at the origin, the top cone's apex at ``(0, 0, height_m)``,
    and the widest cone reaches exactly ``crown_radius_m`` from the z axis.

    Args:
        height_m: total height, metres.
        crown_radius_m: largest horizontal crown radius, metres.
        rng: source of the jitter (cone count, proportions, rim irregularity, twist).

    Returns:
        Parts ``"trunk"`` (``"bark"``) and ``"crown"`` (``"foliage"``).

    Raises:
        ValueError: a size is not positive (the message names it).
    """
    h = _positive("height_m", height_m)
    r = _positive("crown_radius_m", crown_radius_m)
    n_cones = int(rng.integers(2, 4))
    crown_base = h * rng.uniform(0.12, 0.22)
    crown_h = h - crown_base
    cones = []
    for k in range(n_cones):
        z0 = crown_base + crown_h * (0.62 * k / n_cones)
        if k == n_cones - 1:
            apex_z = h
        else:
            apex_z = crown_base + crown_h * (0.62 * (k + 1) / n_cones + rng.uniform(0.22, 0.32))
        radius = r * (1.0 - 0.55 * k / n_cones) * (1.0 if k == 0 else rng.uniform(0.9, 1.0))
        rim = radius * rng.uniform(1.0 - _CONE_RIM_JITTER, 1.0 + _CONE_RIM_JITTER, _CONE_SECTIONS)
        phase = rng.uniform(0.0, 2.0 * np.pi)
        cones.append(_loft([_ring(rim, z0, _CONE_SECTIONS, phase)], apex=np.array([0, 0, apex_z])))
    crown = trimesh.util.concatenate(cones)
    v = crown.vertices.copy()
    v[:, :2] *= r / float(np.hypot(v[:, 0], v[:, 1]).max())  # exact crown radius
    crown.vertices = v
    trunk = _cylinder(
        _trunk_radius(h, r), 0.0, crown_base + 0.3 * (crown_h / n_cones), _TRUNK_SECTIONS
    )
    return [MeshPart("trunk", trunk, "bark"), MeshPart("crown", crown, "foliage")]


def broadleaf_tree(
    height_m: float, crown_radius_m: float, rng: np.random.Generator, *, autumn: bool = False
) -> list[MeshPart]:
    """A broadleaf tree: a bark trunk and a lumpy ellipsoidal crown.

    112 faces (8-gon trunk 32, crown: once-subdivided icosphere 80, with smooth seeded radial
    noise). Local frame as in the module docstring: the trunk base is at the origin, the
    crown's highest point at ``height_m`` and its widest point exactly ``crown_radius_m`` from
    the z axis; the crown's bottom is at 30-40 % of the height.

    Args:
        height_m: total height, metres.
        crown_radius_m: largest horizontal crown radius, metres.
        rng: source of the crown shape and proportions.
        autumn: crown material ``"foliage_autumn"`` instead of ``"foliage"``.

    Returns:
        Parts ``"trunk"`` (``"bark"``) and ``"crown"``.

    Raises:
        ValueError: a size is not positive (the message names it).
    """
    h = _positive("height_m", height_m)
    r = _positive("crown_radius_m", crown_radius_m)
    crown_base = h * rng.uniform(0.30, 0.40)
    crown = _lumpy_sphere(rng, _CROWN_LUMP)
    _fit(crown, r, crown_base, h)
    trunk = _cylinder(
        _trunk_radius(h, r), 0.0, crown_base + 0.4 * (h - crown_base), _TRUNK_SECTIONS
    )
    return [
        MeshPart("trunk", trunk, "bark"),
        MeshPart("crown", crown, "foliage_autumn" if autumn else "foliage"),
    ]


def shrub(
    height_m: float, radius_m: float, rng: np.random.Generator, *, dry: bool = False
) -> list[MeshPart]:
    """A shrub: one lumpy, flattened icosphere resting on the ground.

    80 faces. Local frame as in the module docstring: lowest point at z = 0, highest at
    ``height_m``, widest point exactly ``radius_m`` from the z axis.

    Args:
        height_m: height, metres.
        radius_m: largest horizontal radius, metres.
        rng: source of the shape.
        dry: material ``"foliage_dry"`` instead of ``"foliage"``.

    Returns:
        One part, ``"foliage"``.

    Raises:
        ValueError: a size is not positive (the message names it).
    """
    h = _positive("height_m", height_m)
    r = _positive("radius_m", radius_m)
    bush = _lumpy_sphere(rng, _SHRUB_LUMP)
    _fit(bush, r, 0.0, h)
    return [MeshPart("foliage", bush, "foliage_dry" if dry else "foliage")]


def building(
    length_m: float,
    width_m: float,
    wall_height_m: float,
    *,
    roof_pitch_deg: float = 30.0,
    roof_material: str = "roof",
) -> list[MeshPart]:
    """A house: a box of walls and a gabled roof prism, flush with the walls (no eaves).

    20 faces (walls 12, roof 8). Local frame as in the module docstring: footprint
    ``length_m`` along x by ``width_m`` along y centred on the origin; walls from z = 0 to
    ``wall_height_m``; the ridge runs along x at ``wall_height_m + width_m / 2 *
    tan(roof_pitch_deg)``.

    Args:
        length_m: footprint length along x, metres.
        width_m: footprint width along y, metres.
        wall_height_m: eave height, metres.
        roof_pitch_deg: roof slope, degrees, in (0, 90).
        roof_material: material key of the roof (e.g. ``"roof"``, ``"roof_red"``,
            ``"roof_metal"``).

    Returns:
        Parts ``"walls"`` (``"wall"``) and ``"roof"`` (``roof_material``).

    Raises:
        ValueError: a size is not positive, the pitch is outside (0, 90) or the material is
            unknown (the message names it).
    """
    length = _positive("length_m", length_m)
    width = _positive("width_m", width_m)
    wall = _positive("wall_height_m", wall_height_m)
    pitch = float(roof_pitch_deg)
    if not 0.0 < pitch < 90.0:
        raise ValueError(f"roof_pitch_deg must be in (0, 90) degrees, got {roof_pitch_deg!r}")
    _check_material(roof_material, "roof_material")
    walls = _box([-0.5 * length, -0.5 * width, 0.0], [0.5 * length, 0.5 * width, wall])
    ridge = wall + 0.5 * width * math.tan(math.radians(pitch))
    hx, hy = 0.5 * length, 0.5 * width
    verts = np.array(
        [
            [-hx, -hy, wall],
            [hx, -hy, wall],
            [hx, hy, wall],
            [-hx, hy, wall],
            [-hx, 0.0, ridge],
            [hx, 0.0, ridge],
        ]
    )
    faces = np.array(
        [
            [0, 2, 1],
            [0, 3, 2],  # eave plane (down)
            [0, 1, 5],
            [0, 5, 4],  # south slope (-y)
            [2, 3, 4],
            [2, 4, 5],  # north slope (+y)
            [0, 4, 3],
            [1, 2, 5],
        ]  # gables (-x, +x)
    )
    roof = trimesh.Trimesh(verts, faces, process=False)
    return [MeshPart("walls", walls, "wall"), MeshPart("roof", roof, roof_material)]


def road_vehicle(
    *,
    length_m: float = 4.5,
    width_m: float = 1.8,
    height_m: float = 1.5,
    body_material: str = "car_body",
) -> list[MeshPart]:
    """A road vehicle: body (lower box + roof slab), glass cabin and four wheels.

    200 faces (body 24, glass frustum 16, wheels 4 x 40 with 10-gon cylinders). Local frame
    as in the module docstring: footprint ``length_m`` along x (front at +x) by ``width_m``
    along y (the tyres' outer faces) centred on the origin; wheels touch z = 0; the roof top
    is at ``height_m``.

    Args:
        length_m: overall length, metres.
        width_m: overall width, metres.
        height_m: overall height, metres.
        body_material: material key of the body (e.g. ``"car_body"``, ``"car_body_orange"``).

    Returns:
        Parts ``"body"`` (``body_material``), ``"glass"`` (``"glass"``), ``"wheels"``
        (``"tyre"``).

    Raises:
        ValueError: a size is not positive or the material is unknown (the message names it).
    """
    length = _positive("length_m", length_m)
    width = _positive("width_m", width_m)
    height = _positive("height_m", height_m)
    _check_material(body_material, "body_material")
    wheel_r = min(_CAR_WHEEL_RADIUS_PER_HEIGHT * height, _CAR_WHEEL_RADIUS_PER_LENGTH * length)
    tyre_w = _CAR_WHEEL_WIDTH_PER_WIDTH * width
    hy = 0.5 * width - min(_CAR_SIDE_INSET_M, 0.25 * tyre_w)  # body half-width
    belt = _CAR_BELT_PER_HEIGHT * height
    roof_lo = height * (1.0 - _CAR_ROOF_PER_HEIGHT)
    lower = _box([-0.5 * length, -hy, 0.55 * wheel_r], [0.5 * length, hy, belt])
    cabin_x = -0.05 * length
    top_hx, top_hy = 0.21 * length, 0.80 * hy
    roof = _box(
        [cabin_x - top_hx - 0.01 * length, -top_hy - 0.01 * width, roof_lo],
        [cabin_x + top_hx + 0.01 * length, top_hy + 0.01 * width, height],
    )
    glass = _rect_frustum((0.28 * length, 0.95 * hy), (top_hx, top_hy), belt, roof_lo, cabin_x)
    wheels = []
    axle_x = 0.5 * length - 1.6 * wheel_r
    for sx in (-1.0, 1.0):
        for sy in (-1.0, 1.0):
            # A vertex at -90 degrees, which the rotation below turns into the ground contact.
            w = _cylinder(wheel_r, -0.5 * tyre_w, 0.5 * tyre_w, _WHEEL_SECTIONS, -0.5 * np.pi)
            w.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))
            w.apply_translation([sx * axle_x, sy * (0.5 * width - 0.5 * tyre_w), wheel_r])
            wheels.append(w)
    return [
        MeshPart("body", trimesh.util.concatenate([lower, roof]), body_material),
        MeshPart("glass", glass, "glass"),
        MeshPart("wheels", trimesh.util.concatenate(wheels), "tyre"),
    ]


# ---------------------------------------------------------------------------------------------
# MuJoCo glue
# ---------------------------------------------------------------------------------------------


def add_default_materials(spec: mujoco.MjSpec, *, prefix: str = "mat_") -> dict[str, str]:
    """Add one flat-coloured material asset per :data:`MATERIAL_KEYS` entry.

    A stand-in palette (no textures) for tests and simple scenes; scenes may map the keys to
    their own materials instead.

    Returns:
        Material key -> material asset name (``prefix + key``).
    """
    names = {}
    for key in MATERIAL_KEYS:
        spec.add_material(name=f"{prefix}{key}", rgba=list(_DEFAULT_RGBA[key]))
        names[key] = f"{prefix}{key}"
    return names


def _material_names(parts: Sequence[MeshPart], materials: Mapping[str, str]) -> list[str]:
    out = []
    for p in parts:
        if p.material not in materials:
            raise ValueError(
                f"materials: no material asset for key {p.material!r} (part {p.name!r})"
            )
        out.append(materials[p.material])
    return out


def add_mesh_parts(
    spec: mujoco.MjSpec,
    parts: Sequence[MeshPart],
    *,
    asset_prefix: str,
    materials: Mapping[str, str],
) -> list[str]:
    """Add each part once as a mesh asset named ``asset_prefix + part.name``.

    The vertices are the part's local-frame metres unchanged; the mesh uses shell inertia
    (module docstring), so any surface compiles.

    Args:
        spec: the spec to add to.
        parts: the parts (distinct names).
        asset_prefix: prefix making the names unique in the spec (e.g. ``"conifer3_"``).
        materials: material key -> material asset name; must cover every part's key (checked
            here so a missing mapping fails before compilation).

    Returns:
        The mesh asset names, in the order of ``parts``.

    Raises:
        ValueError: a part's material key has no entry in ``materials``, or two parts share a
            name.
    """
    _material_names(parts, materials)
    names = [f"{asset_prefix}{p.name}" for p in parts]
    if len(set(names)) != len(names):
        raise ValueError(f"parts: duplicate part names {[p.name for p in parts]}")
    for name, p in zip(names, parts, strict=True):
        mesh = spec.add_mesh(
            name=name,
            uservert=np.asarray(p.mesh.vertices, dtype=np.float64).ravel().tolist(),
            userface=np.asarray(p.mesh.faces, dtype=np.int64).ravel().tolist(),
        )
        mesh.inertia = mujoco.mjtMeshInertia.mjMESH_INERTIA_SHELL
    return names


def add_mesh_instance(
    body: mujoco.MjsBody,
    mesh_names: Sequence[str],
    materials_for_parts: Sequence[str],
    *,
    name_prefix: str,
    pos: Sequence[float],
    yaw_rad: float,
    group: int = 0,
) -> list[mujoco.MjsGeom]:
    """Place one instance of an object: one mesh geom per part, in ``body``'s frame.

    The geoms are visual and ray-cast only (``contype = conaffinity = 0``: clutter never
    collides). Each is named ``name_prefix + mesh_name``.

    Args:
        body: the parent body (usually ``spec.worldbody``).
        mesh_names: mesh asset names (from :func:`add_mesh_parts`).
        materials_for_parts: the material asset name of each mesh, same length.
        name_prefix: prefix making the geom names unique (e.g. ``"tree0042_"``).
        pos: the local frame's origin (the ground contact point) in ``body``'s frame, metres.
        yaw_rad: rotation of the local frame about +z, radians (counter-clockwise from +x).
        group: MuJoCo geom group (visibility class).

    Returns:
        The geoms, in the order of ``mesh_names``.

    Raises:
        ValueError: the two sequences differ in length or ``pos`` is not 3 finite numbers.
    """
    if len(mesh_names) != len(materials_for_parts):
        raise ValueError(
            f"materials_for_parts: {len(materials_for_parts)} names for {len(mesh_names)} meshes"
        )
    p = np.asarray(pos, dtype=np.float64)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise ValueError(f"pos must be 3 finite numbers (metres), got {pos!r}")
    half = 0.5 * float(yaw_rad)
    quat = [math.cos(half), 0.0, 0.0, math.sin(half)]
    return [
        body.add_geom(
            name=f"{name_prefix}{mesh}",
            type=mujoco.mjtGeom.mjGEOM_MESH,
            meshname=mesh,
            material=mat,
            pos=p.tolist(),
            quat=quat,
            contype=0,
            conaffinity=0,
            group=int(group),
        )
        for mesh, mat in zip(mesh_names, materials_for_parts, strict=True)
    ]


class MeshLibrary:
    """Seeded variants per clutter kind, added to a spec once and instanced many times.

    MuJoCo cannot scale a mesh per geom, so variety comes from the variants (sizes drawn from
    the ranges below) plus a per-instance yaw and an optional material swap (a green conifer
    mesh drawn as a dry one). Variant sizes: conifer 8-20 m tall, crown radius 0.18-0.28 of
    the height; broadleaf 6-15 m, 0.28-0.42 (every third one autumn-coloured); shrub
    0.6-1.8 m tall, radius 0.6-1.4 of the height (every fourth one dry); building 8-18 x
    6-10 m, walls 2.7-5.5 m, pitch 18-40 degrees, roof materials cycling ``roof``,
    ``roof_red``, ``roof_metal``; vehicle presets 4.5 x 1.8 x 1.5 m (car), 4.8 x 1.95 x 1.8 m
    (SUV), 5.3 x 2.0 x 2.2 m (van), bodies alternating ``car_body`` / ``car_body_orange``.

    Build with :meth:`build`; read with :meth:`variants` and place with :meth:`instance`.
    """

    def __init__(
        self, variants: Mapping[str, Sequence[MeshVariant]], materials: Mapping[str, str]
    ) -> None:
        self._variants = {k: tuple(v) for k, v in variants.items()}
        self._materials = dict(materials)

    @classmethod
    def build(
        cls,
        spec: mujoco.MjSpec,
        rng: np.random.Generator,
        materials: Mapping[str, str],
        *,
        n_variants: Mapping[str, int] | None = None,
        asset_prefix: str = "clutter_",
    ) -> MeshLibrary:
        """Build the variants and add their mesh assets to ``spec``.

        Args:
            spec: the spec receiving the mesh assets (named
                ``f"{asset_prefix}{kind}{index}_{part}"``).
            rng: source of every variant's size and shape.
            materials: material key -> material asset name, covering every key used.
            n_variants: variants per kind (defaults: conifer 6, broadleaf 6, shrub 4,
                building 3, vehicle 3); kinds left out get their default, 0 skips a kind.
            asset_prefix: prefix of the mesh asset names.

        Returns:
            The library.

        Raises:
            ValueError: an unknown kind or a negative count in ``n_variants``, or a material
                key missing from ``materials``.
        """
        counts = dict(_DEFAULT_VARIANTS)
        for kind, n in (n_variants or {}).items():
            if kind not in CLUTTER_KINDS:
                raise ValueError(f"n_variants: unknown kind {kind!r}; known: {CLUTTER_KINDS}")
            if int(n) < 0:
                raise ValueError(f"n_variants[{kind!r}] must be >= 0, got {n!r}")
            counts[kind] = int(n)
        out: dict[str, list[MeshVariant]] = {}
        for kind in CLUTTER_KINDS:
            out[kind] = []
            for i in range(counts[kind]):
                parts = _variant_parts(kind, i, rng)
                names = add_mesh_parts(
                    spec, parts, asset_prefix=f"{asset_prefix}{kind}{i}_", materials=materials
                )
                verts = np.vstack([p.mesh.vertices for p in parts])
                out[kind].append(
                    MeshVariant(
                        kind=kind,
                        index=i,
                        parts=tuple(parts),
                        mesh_names=tuple(names),
                        height_m=float(verts[:, 2].max()),
                        footprint_radius_m=float(np.hypot(verts[:, 0], verts[:, 1]).max()),
                    )
                )
        return cls(out, materials)

    def variants(self, kind: str) -> tuple[MeshVariant, ...]:
        """The variants of ``kind`` (one of :data:`CLUTTER_KINDS`)."""
        if kind not in self._variants:
            raise ValueError(f"kind: unknown kind {kind!r}; known: {CLUTTER_KINDS}")
        return self._variants[kind]

    def instance(
        self,
        body: mujoco.MjsBody,
        kind: str,
        variant: int,
        pos: Sequence[float],
        yaw_rad: float,
        name_prefix: str,
        *,
        group: int = 0,
        material_swap: Mapping[str, str] | None = None,
    ) -> list[mujoco.MjsGeom]:
        """Place variant ``variant`` of ``kind`` at ``pos`` (body frame, metres) with a yaw.

        Args:
            body: parent body.
            kind: one of :data:`CLUTTER_KINDS`.
            variant: index in ``range(len(self.variants(kind)))``.
            pos: ground contact point in ``body``'s frame, metres.
            yaw_rad: rotation about +z, radians.
            name_prefix: prefix making the geom names unique in the spec.
            group: MuJoCo geom group.
            material_swap: material key -> key drawn instead for this instance (e.g.
                ``{"foliage": "foliage_dry"}``); the replacement must be in the library's
                material mapping.

        Returns:
            One geom per part (see :func:`add_mesh_instance`).

        Raises:
            ValueError: unknown kind, variant index out of range, or unknown / unmapped
                material key (the message names it).
        """
        variants = self.variants(kind)
        if not 0 <= int(variant) < len(variants):
            raise ValueError(f"variant: {variant!r} out of range for {len(variants)} {kind}s")
        v = variants[int(variant)]
        swap = dict(material_swap or {})
        for src, dst in swap.items():
            _check_material(src, "material_swap")
            _check_material(dst, "material_swap")
        keys = [swap.get(p.material, p.material) for p in v.parts]
        mats = []
        for key in keys:
            if key not in self._materials:
                raise ValueError(f"material_swap: no material asset for key {key!r}")
            mats.append(self._materials[key])
        return add_mesh_instance(
            body,
            v.mesh_names,
            mats,
            name_prefix=name_prefix,
            pos=pos,
            yaw_rad=yaw_rad,
            group=group,
        )


def _variant_parts(kind: str, index: int, rng: np.random.Generator) -> list[MeshPart]:
    if kind == "conifer":
        h = rng.uniform(*_CONIFER_HEIGHT_M)
        return conifer(h, h * rng.uniform(*_CONIFER_CROWN_PER_HEIGHT), rng)
    if kind == "broadleaf":
        h = rng.uniform(*_BROADLEAF_HEIGHT_M)
        r = h * rng.uniform(*_BROADLEAF_CROWN_PER_HEIGHT)
        return broadleaf_tree(h, r, rng, autumn=index % 3 == 2)
    if kind == "shrub":
        h = rng.uniform(*_SHRUB_HEIGHT_M)
        return shrub(h, h * rng.uniform(*_SHRUB_RADIUS_PER_HEIGHT), rng, dry=index % 4 == 3)
    if kind == "building":
        return building(
            rng.uniform(*_BUILDING_LENGTH_M),
            rng.uniform(*_BUILDING_WIDTH_M),
            rng.uniform(*_BUILDING_WALL_M),
            roof_pitch_deg=rng.uniform(*_BUILDING_PITCH_DEG),
            roof_material=("roof", "roof_red", "roof_metal")[index % 3],
        )
    length, width, height = _VEHICLE_PRESETS_M[index % len(_VEHICLE_PRESETS_M)]
    return road_vehicle(
        length_m=length,
        width_m=width,
        height_m=height,
        body_material=("car_body", "car_body_orange")[index % 2],
    )
