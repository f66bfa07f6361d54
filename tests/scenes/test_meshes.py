"""Clutter meshes: closed low-poly solids of the requested sizes, placed exactly by MuJoCo."""

import math

import mujoco
import numpy as np
import pytest
import trimesh

from scenes.meshes import (
    CLUTTER_KINDS,
    MATERIAL_KEYS,
    MeshLibrary,
    MeshPart,
    add_default_materials,
    add_mesh_instance,
    add_mesh_parts,
    broadleaf_tree,
    building,
    conifer,
    road_vehicle,
    shrub,
)
from scenes.terrain import Terrain, add_heightfield

_BUILDERS = {
    "conifer": lambda rng: conifer(14.0, 3.5, rng),
    "broadleaf": lambda rng: broadleaf_tree(11.0, 4.2, rng),
    "shrub": lambda rng: shrub(1.2, 1.5, rng),
    "building": lambda rng: building(12.0, 8.0, 3.2, roof_pitch_deg=35.0),
    "vehicle": lambda rng: road_vehicle(),
}
_MAX_FACES = {"conifer": 104, "broadleaf": 112, "shrub": 80, "building": 20, "vehicle": 200}


def _yaw_matrix(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _placed(parts, pos, yaw) -> trimesh.Trimesh:
    """The parts' union moved from the local frame to the world by (pos, yaw)."""
    mesh = trimesh.util.concatenate([p.mesh for p in parts])
    return trimesh.Trimesh(
        mesh.vertices @ _yaw_matrix(yaw).T + np.asarray(pos), mesh.faces, process=False
    )


def _oracle_down(mesh: trimesh.Trimesh, xy: np.ndarray) -> np.ndarray:
    """Height of the first surface hit by vertical rays from above (NaN: miss), exact maths."""
    tri = mesh.vertices[mesh.faces]  # (F, 3, 3)
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    p = xy[:, None, :]  # (R, 1, 2)

    def cross2(u, v):
        return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]

    area = cross2(b[:, :2] - a[:, :2], c[:, :2] - a[:, :2])  # (F,)
    ok = np.abs(area) > 1e-12
    w0 = cross2(b[:, :2] - p, c[:, :2] - p) / np.where(ok, area, 1.0)
    w1 = cross2(c[:, :2] - p, a[:, :2] - p) / np.where(ok, area, 1.0)
    w2 = 1.0 - w0 - w1
    inside = ok & (w0 >= 0) & (w1 >= 0) & (w2 >= 0)
    z = w0 * a[:, 2] + w1 * b[:, 2] + w2 * c[:, 2]
    z = np.where(inside, z, -np.inf).max(axis=1)
    return np.where(np.isfinite(z), z, np.nan)


def _compile_one(parts, pos, yaw, *, parent_pos=None):
    spec = mujoco.MjSpec()
    mats = add_default_materials(spec)
    names = add_mesh_parts(spec, parts, asset_prefix="obj_", materials=mats)
    body = spec.worldbody
    if parent_pos is not None:
        body = spec.worldbody.add_body(name="holder", pos=list(parent_pos))
    add_mesh_instance(
        body, names, [mats[p.material] for p in parts], name_prefix="i0_", pos=pos, yaw_rad=yaw
    )
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data


def _ray_down(model, data, xy: np.ndarray, top: float) -> np.ndarray:
    gid = np.zeros(1, np.int32)
    out = []
    for x, y in xy:
        d = mujoco.mj_ray(
            model, data, np.array([x, y, top]), np.array([0.0, 0.0, -1.0]), None, 1, -1, gid, None
        )
        out.append(top - d if d >= 0.0 else np.nan)
    return np.array(out)


def test_material_vocabulary_is_the_documented_one():
    assert MATERIAL_KEYS == (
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


@pytest.mark.parametrize("kind", list(_BUILDERS))
@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_parts_are_closed_outward_solids_within_the_face_budget(kind, seed):
    parts = _BUILDERS[kind](np.random.default_rng(seed))
    assert len({p.name for p in parts}) == len(parts)
    assert len({p.material for p in parts}) == len(parts)  # one part per material
    for p in parts:
        assert p.material in MATERIAL_KEYS
        assert p.mesh.is_winding_consistent and p.mesh.is_watertight, (kind, p.name)
        assert p.mesh.volume > 0.0, (kind, p.name)  # outward normals
        # No degenerate (zero-area) faces.
        assert np.all(p.mesh.area_faces > 1e-9), (kind, p.name)
    faces = sum(len(p.mesh.faces) for p in parts)
    assert faces <= _MAX_FACES[kind]
    if kind in ("conifer", "broadleaf", "shrub"):
        assert faces <= 300


def test_conifer_has_two_or_three_cones_and_exact_size():
    cone_counts = set()
    for seed in range(12):
        trunk, crown = conifer(16.0, 3.0, np.random.default_rng(seed))
        assert (trunk.material, crown.material) == ("bark", "foliage")
        cone_counts.add(len(crown.mesh.faces) // 24)  # a 12-gon cone has 24 faces
        v = np.vstack([trunk.mesh.vertices, crown.mesh.vertices])
        assert v[:, 2].min() == pytest.approx(0.0, abs=1e-12)
        assert v[:, 2].max() == pytest.approx(16.0, abs=1e-12)
        assert np.hypot(v[:, 0], v[:, 1]).max() == pytest.approx(3.0, abs=1e-12)
        # The trunk starts on the ground at the origin and ends inside the crown.
        assert trunk.mesh.vertices[:, 2].min() == 0.0
        assert trunk.mesh.vertices[:, 2].max() > crown.mesh.vertices[:, 2].min()
        assert np.allclose(trunk.mesh.vertices[:, :2].mean(axis=0), 0.0, atol=1e-9)
    assert cone_counts == {2, 3}


@pytest.mark.parametrize("autumn", [False, True])
def test_broadleaf_size_and_material(autumn):
    trunk, crown = broadleaf_tree(9.0, 3.6, np.random.default_rng(5), autumn=autumn)
    assert crown.material == ("foliage_autumn" if autumn else "foliage")
    v = crown.mesh.vertices
    assert v[:, 2].max() == pytest.approx(9.0, abs=1e-12)
    assert np.hypot(v[:, 0], v[:, 1]).max() == pytest.approx(3.6, abs=1e-12)
    assert 0.3 * 9.0 <= v[:, 2].min() <= 0.4 * 9.0 + 1e-9
    assert trunk.mesh.vertices[:, 2].min() == 0.0
    # Lumpy: the crown is not an ellipsoid (vertex radii after normalisation vary).
    centre = v.mean(axis=0)
    radii = np.linalg.norm((v - centre) / (np.ptp(v, axis=0) / 2), axis=1)
    assert radii.std() > 0.03


@pytest.mark.parametrize("dry", [False, True])
def test_shrub_size_and_material(dry):
    (bush,) = shrub(0.9, 1.3, np.random.default_rng(2), dry=dry)
    assert bush.material == ("foliage_dry" if dry else "foliage")
    v = bush.mesh.vertices
    assert (v[:, 2].min(), v[:, 2].max()) == pytest.approx((0.0, 0.9), abs=1e-12)
    assert np.hypot(v[:, 0], v[:, 1]).max() == pytest.approx(1.3, abs=1e-12)


def test_building_footprint_walls_and_ridge():
    walls, roof = building(12.0, 8.0, 3.2, roof_pitch_deg=35.0, roof_material="roof_red")
    assert (walls.material, roof.material) == ("wall", "roof_red")
    ridge = 3.2 + 4.0 * math.tan(math.radians(35.0))
    assert np.allclose(walls.mesh.bounds, [[-6, -4, 0], [6, 4, 3.2]])
    assert np.allclose(roof.mesh.bounds, [[-6, -4, 3.2], [6, 4, ridge]])
    assert roof.mesh.volume == pytest.approx(12.0 * 0.5 * 8.0 * (ridge - 3.2))


def test_vehicle_footprint_height_and_wheels_on_the_ground():
    body, glass, wheels = road_vehicle(
        length_m=5.0, width_m=2.0, height_m=1.8, body_material="car_body_orange"
    )
    assert [p.material for p in (body, glass, wheels)] == ["car_body_orange", "glass", "tyre"]
    v = np.vstack([p.mesh.vertices for p in (body, glass, wheels)])
    assert np.allclose(v.min(axis=0), [-2.5, -1.0, 0.0]) and np.allclose(
        v.max(axis=0), [2.5, 1.0, 1.8]
    )
    assert wheels.mesh.body_count == 4
    assert wheels.mesh.vertices[:, 2].min() == pytest.approx(0.0, abs=1e-12)
    assert body.mesh.vertices[:, 2].min() > 0.0  # ground clearance


@pytest.mark.parametrize("kind", ["conifer", "broadleaf", "shrub"])
def test_seeded_builders_are_deterministic_per_seed(kind):
    a = _BUILDERS[kind](np.random.default_rng(7))
    b = _BUILDERS[kind](np.random.default_rng(7))
    c = _BUILDERS[kind](np.random.default_rng(8))
    for pa, pb in zip(a, b, strict=True):
        assert np.array_equal(pa.mesh.vertices, pb.mesh.vertices)
        assert np.array_equal(pa.mesh.faces, pb.mesh.faces)
    assert not all(
        pa.mesh.vertices.shape == pc.mesh.vertices.shape
        and np.array_equal(pa.mesh.vertices, pc.mesh.vertices)
        for pa, pc in zip(a, c, strict=False)
    )


@pytest.mark.parametrize(
    ("call", "arg"),
    [
        (lambda v: conifer(v, 2.0, np.random.default_rng(0)), "height_m"),
        (lambda v: conifer(10.0, v, np.random.default_rng(0)), "crown_radius_m"),
        (lambda v: broadleaf_tree(v, 2.0, np.random.default_rng(0)), "height_m"),
        (lambda v: broadleaf_tree(10.0, v, np.random.default_rng(0)), "crown_radius_m"),
        (lambda v: shrub(v, 1.0, np.random.default_rng(0)), "height_m"),
        (lambda v: shrub(1.0, v, np.random.default_rng(0)), "radius_m"),
        (lambda v: building(v, 8.0, 3.0), "length_m"),
        (lambda v: building(10.0, v, 3.0), "width_m"),
        (lambda v: building(10.0, 8.0, v), "wall_height_m"),
        (lambda v: road_vehicle(length_m=v), "length_m"),
        (lambda v: road_vehicle(width_m=v), "width_m"),
        (lambda v: road_vehicle(height_m=v), "height_m"),
    ],
)
@pytest.mark.parametrize("value", [0.0, -1.0, float("nan")])
def test_non_positive_sizes_raise_naming_the_argument(call, arg, value):
    with pytest.raises(ValueError, match=arg):
        call(value)


@pytest.mark.parametrize("pitch", [0.0, 90.0, -10.0])
def test_roof_pitch_outside_range_raises(pitch):
    with pytest.raises(ValueError, match="roof_pitch_deg"):
        building(10.0, 8.0, 3.0, roof_pitch_deg=pitch)


def test_unknown_material_keys_raise_naming_the_key():
    with pytest.raises(ValueError, match="thatch"):
        building(10.0, 8.0, 3.0, roof_material="thatch")
    with pytest.raises(ValueError, match="chrome"):
        road_vehicle(body_material="chrome")
    with pytest.raises(ValueError, match="moss"):
        MeshPart("x", trimesh.creation.box(), "moss")
    spec = mujoco.MjSpec()
    parts = building(10.0, 8.0, 3.0)
    with pytest.raises(ValueError, match="'roof'"):
        add_mesh_parts(spec, parts, asset_prefix="b_", materials={"wall": "w"})
    mats = add_default_materials(spec)
    lib = MeshLibrary.build(spec, np.random.default_rng(0), mats, n_variants={"conifer": 1})
    with pytest.raises(ValueError, match="lichen"):
        lib.instance(
            spec.worldbody, "conifer", 0, [0, 0, 0], 0.0, "t_", material_swap={"foliage": "lichen"}
        )


def test_add_mesh_instance_checks_its_inputs():
    spec = mujoco.MjSpec()
    with pytest.raises(ValueError, match="materials_for_parts"):
        add_mesh_instance(
            spec.worldbody, ["a", "b"], ["m"], name_prefix="x", pos=[0, 0, 0], yaw_rad=0
        )
    with pytest.raises(ValueError, match="pos"):
        add_mesh_instance(spec.worldbody, ["a"], ["m"], name_prefix="x", pos=[0, 0], yaw_rad=0)


@pytest.mark.parametrize("kind", list(_BUILDERS))
@pytest.mark.parametrize("parent_pos", [None, (10.0, -4.0, 2.5)])
def test_compiled_instance_is_the_local_mesh_at_pos_and_yaw(kind, parent_pos):
    """MuJoCo recentres mesh vertices at compile; the rendered surface must not move."""
    parts = _BUILDERS[kind](np.random.default_rng(11))
    pos, yaw = np.array([3.2, -1.7, 0.4]), 0.7
    model, data = _compile_one(parts, pos.tolist(), yaw, parent_pos=parent_pos)
    world_pos = pos + (np.zeros(3) if parent_pos is None else np.asarray(parent_pos))
    expected = _placed(parts, world_pos, yaw)

    # MuJoCo did move the vertices (to the inertial frame) and offset the geoms to match ...
    assert np.abs(model.mesh_pos).max() > 0.05
    # ... so compiled vertices placed by the compiled geom frames are the local vertices moved.
    for g, p in enumerate(parts):
        m = model.geom_dataid[g]
        vert = model.mesh_vert[
            model.mesh_vertadr[m] : model.mesh_vertadr[m] + model.mesh_vertnum[m]
        ]
        world = vert @ data.geom_xmat[g].reshape(3, 3).T + data.geom_xpos[g]
        want = p.mesh.vertices @ _yaw_matrix(yaw).T + world_pos
        gap = np.linalg.norm(world[:, None, :] - want[None, :, :], axis=2)
        assert gap.min(axis=1).max() < 1e-5 and gap.min(axis=0).max() < 1e-5

    # Vertical rays agree with exact ray casting on the trimesh geometry, hits and misses.
    rng = np.random.default_rng(0)
    reach = 1.1 * float(np.hypot(*(expected.vertices[:, :2] - world_pos[:2]).T).max())
    rho, phi = reach * np.sqrt(rng.uniform(0, 1, 150)), rng.uniform(0, 2 * np.pi, 150)
    xy = world_pos[:2] + np.column_stack([rho * np.cos(phi), rho * np.sin(phi)])
    top = float(expected.vertices[:, 2].max()) + 20.0
    got, want = _ray_down(model, data, xy, top), _oracle_down(expected, xy)
    assert np.array_equal(np.isnan(got), np.isnan(want))
    assert np.nanmax(np.abs(got - want)) < 1e-3
    assert np.count_nonzero(~np.isnan(got)) > 30


def test_ray_hits_building_ridge_and_tree_tops_at_their_heights():
    pos, yaw = np.array([-5.0, 8.0, 1.5]), -1.1
    # Building ridge (along local x), hit 1 cm to the side of it.
    parts = building(12.0, 8.0, 3.2, roof_pitch_deg=35.0)
    model, data = _compile_one(parts, pos.tolist(), yaw)
    ridge = 1.5 + 3.2 + 4.0 * math.tan(math.radians(35.0))
    local = np.array([[2.0, 0.01, 0.0], [-5.0, -0.01, 0.0]])
    xy = (local @ _yaw_matrix(yaw).T + pos)[:, :2]
    assert np.allclose(_ray_down(model, data, xy, 50.0), ridge, atol=0.01)
    # Eaves: just inside a wall, the roof is at the wall height.
    xy = (np.array([[0.0, 3.99, 0.0]]) @ _yaw_matrix(yaw).T + pos)[:, :2]
    assert _ray_down(model, data, xy, 50.0) == pytest.approx([1.5 + 3.2], abs=0.01)

    # Conifer apex at (0, 0, height): a ray 0.5 mm off the axis hits within 1 cm of the top.
    parts = conifer(15.0, 3.0, np.random.default_rng(4))
    model, data = _compile_one(parts, pos.tolist(), yaw)
    xy = pos[None, :2] + 0.0005
    hit = _ray_down(model, data, xy, 50.0)
    assert hit == pytest.approx([16.5], abs=0.01)
    assert hit == pytest.approx(_oracle_down(_placed(parts, pos, yaw), xy), abs=1e-4)

    # Broadleaf crown top: aim next to its highest vertex, inside an adjacent face.
    parts = broadleaf_tree(11.0, 4.0, np.random.default_rng(4))
    crown = parts[1].mesh
    top = int(np.argmax(crown.vertices[:, 2]))
    face = crown.faces[np.flatnonzero((crown.faces == top).any(axis=1))[0]]
    aim = 0.99 * crown.vertices[top] + 0.01 * crown.vertices[face].mean(axis=0)
    model, data = _compile_one(parts, pos.tolist(), yaw)
    xy = (aim[None, :] @ _yaw_matrix(yaw).T + pos)[:, :2]
    assert _ray_down(model, data, xy, 50.0) == pytest.approx([12.5], abs=0.01)


def test_thin_and_open_parts_compile_with_shell_inertia():
    quad = trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [1, 1, 0.0], [0, 1, 0]], [[0, 1, 2], [0, 2, 3]])
    sliver = trimesh.creation.box(extents=[2.0, 1.0, 1e-6])
    inverted = trimesh.creation.box(extents=[1.0, 1.0, 1.0])
    inverted.invert()
    parts = [
        MeshPart("quad", quad, "asphalt"),
        MeshPart("sliver", sliver, "glass"),
        MeshPart("inverted", inverted, "wall"),
    ]
    spec = mujoco.MjSpec()
    mats = add_default_materials(spec)
    names = add_mesh_parts(spec, parts, asset_prefix="odd_", materials=mats)
    assert names == ["odd_quad", "odd_sliver", "odd_inverted"]
    assert all(spec.mesh(n).inertia == mujoco.mjtMeshInertia.mjMESH_INERTIA_SHELL for n in names)
    body = spec.worldbody.add_body(name="static")
    add_mesh_instance(
        body, names, [mats[p.material] for p in parts], name_prefix="o_", pos=[0, 0, 0], yaw_rad=0.0
    )
    model = spec.compile()
    assert model.nmesh == 3 and model.ngeom == 3


def test_library_instances_one_asset_many_times_without_collisions():
    spec = mujoco.MjSpec()
    mats = add_default_materials(spec)
    lib = MeshLibrary.build(spec, np.random.default_rng(3), mats)
    assert {k: len(lib.variants(k)) for k in CLUTTER_KINDS} == {
        "conifer": 6,
        "broadleaf": 6,
        "shrub": 4,
        "building": 3,
        "vehicle": 3,
    }
    for v in lib.variants("conifer"):
        assert 8.0 <= v.height_m <= 20.0
        assert 0.18 * v.height_m - 1e-9 <= v.footprint_radius_m <= 0.28 * v.height_m + 1e-9
    assert {p.material for v in lib.variants("broadleaf") for p in v.parts} >= {"foliage_autumn"}
    for i in range(10):
        lib.instance(spec.worldbody, "conifer", 2, [i * 5.0, 0.0, 0.0], 0.3 * i, f"c{i}_", group=1)
    lib.instance(
        spec.worldbody,
        "conifer",
        2,
        [0.0, 9.0, 0.0],
        0.0,
        "dry_",
        material_swap={"foliage": "foliage_dry"},
    )
    model = spec.compile()
    n_meshes = sum(len(v.parts) for k in CLUTTER_KINDS for v in lib.variants(k))
    assert model.nmesh == n_meshes and model.ngeom == 22
    crown = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_MESH, "clutter_conifer2_crown")
    assert np.count_nonzero(model.geom_dataid == crown) == 11
    assert np.all(model.geom_contype == 0) and np.all(model.geom_conaffinity == 0)
    assert np.count_nonzero(model.geom_group == 1) == 20

    def matid(geom):
        gid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, geom)
        return mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_MATERIAL, model.geom_matid[gid])

    assert matid("c0_clutter_conifer2_crown") == mats["foliage"]
    assert matid("dry_clutter_conifer2_crown") == mats["foliage_dry"]
    assert matid("dry_clutter_conifer2_trunk") == mats["bark"]
    with pytest.raises(ValueError, match="variant"):
        lib.instance(spec.worldbody, "conifer", 6, [0, 0, 0], 0.0, "x_")
    with pytest.raises(ValueError, match="tank"):
        lib.variants("tank")
    with pytest.raises(ValueError, match="tank"):
        MeshLibrary.build(spec, np.random.default_rng(0), mats, n_variants={"tank": 2})


def test_library_is_deterministic_per_seed():
    def crowns(seed):
        spec = mujoco.MjSpec()
        lib = MeshLibrary.build(spec, np.random.default_rng(seed), add_default_materials(spec))
        return [v.parts[-1].mesh.vertices for v in lib.variants("broadleaf")]

    assert all(np.array_equal(a, b) for a, b in zip(crowns(1), crowns(1), strict=True))
    assert not np.array_equal(crowns(1)[0], crowns(2)[0])


def test_world_sized_spec_compiles():
    """500 plants, 5 buildings, 3 vehicles on a 201 x 201 heightfield compile into the
    expected geoms; the compile time is a benchmark figure (``firebench bench scenes``)."""
    rng = np.random.default_rng(0)
    spec = mujoco.MjSpec()
    add_heightfield(spec, Terrain(np.zeros((201, 201)), 2.0, (-201.0, -201.0)))
    mats = add_default_materials(spec)
    lib = MeshLibrary.build(spec, rng, mats)
    for i in range(500):
        kind = ("conifer", "broadleaf", "shrub")[i % 3]
        variant = int(rng.integers(len(lib.variants(kind))))
        xy = rng.uniform(-190.0, 190.0, 2)
        lib.instance(
            spec.worldbody, kind, variant, [xy[0], xy[1], 0.0], rng.uniform(0, 6.3), f"p{i}_"
        )
    for i in range(5):
        lib.instance(
            spec.worldbody, "building", i % 3, [40.0 * i - 80.0, 60.0, 0.0], 0.2 * i, f"h{i}_"
        )
    for i in range(3):
        lib.instance(spec.worldbody, "vehicle", i, [10.0 * i, -30.0, 0.0], 1.0, f"v{i}_")
    model = spec.compile()
    assert model.ngeom == 1 + 500 * 2 - sum(1 for i in range(500) if i % 3 == 2) + 5 * 2 + 3 * 3
