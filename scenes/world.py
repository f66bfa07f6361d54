"""The world: one MuJoCo model composed of entities, its time evolution and its ground truth.

:func:`build_world` composes, with ``mujoco.MjSpec`` and one builder per entity:

* the terrain heightfield (:mod:`scenes.terrain`) wearing a seeded procedural texture drawn
  from the land-cover map (:mod:`scenes.landcover`);
* clutter placed by land cover: trees and shrubs from a seeded :class:`scenes.meshes.
  MeshLibrary`, a few buildings beside the road and a road vehicle on it (ordinary colours:
  fire-coloured objects exist only as labelled distractors);
* distractors (:mod:`scenes.distractors`) and fires (:mod:`scenes.fire`);
* the helicopters (:mod:`scenes.helicopter`), each its own spec attached with the prefix
  ``<name>/`` so that names stay namespaced (``marvin/uv``, ``heliv/ir``);
* a sky, a directional sun and ambient light.

**Rendering cost (decision).** No light casts shadows: on the 2-core CPU renderer one shadow
pass costs ~2.5x the frame (22 -> 9 frames/s at 640x480 on a 201x201 heightfield), which the
10 frames/s bar cannot afford; sun-facing slopes are still shaded by the directional light.
The heightfield has one vertex per DEM sample, so a 400 m scene on a 2 m DEM (201 x 201) is
the paper's field at the measured 22 frames/s budget; the fuser's 1 m grid samples the same
DEM bilinearly (:meth:`World.check_grid`).

**Time.** :meth:`World.advance_to` steps the physics (helicopters under their tracking
controllers, gusts from per-vehicle seeded turbulence), then the fires (spread and flicker),
and places the flame and smoke geometry for the current time, so a render or ray cast that
follows sees the world as it is.

**Ground truth.** :meth:`World.truth` (fires, distractors, vehicles' true poses), the burning
footprint on any grid (:meth:`World.burning_footprint`), the land cover, and per-geom labels
(:attr:`World.geom_category`, :meth:`World.geom_label`). The fuser receives only the
navigation estimates (:meth:`World.sensor_pose_estimate`), never these.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import cv2
import mujoco
import numpy as np

from scenes import meshes
from scenes.cameras import CameraIntrinsics, SensorMount, camera_pose_cv
from scenes.distractors import DistractorConfig, DistractorEntity, DistractorTruth
from scenes.fire import FireConfig, FireEntity, FireTruth
from scenes.fire_dynamics import CellularFireSpread, FireState, disk_footprint
from scenes.flight import Trajectory, Turbulence
from scenes.helicopter import HELIV, MARVIN, Helicopter, HelicopterType, PayloadConfig
from scenes.helicopter import build_helicopter as _build_helicopter
from scenes.landcover import (
    SURFACES,
    LandCover,
    LandCoverClass,
    generate_land_cover,
    ground_texture,
    heightfield_extent_m,
)
from scenes.navigation import (
    HELIV_NAV,
    MARVIN_NAV,
    NavigationErrorModel,
    NavigationEstimate,
    NavigationEstimator,
)
from scenes.render import Frame, SceneRenderer
from scenes.terrain import Terrain, add_heightfield

_VEHICLE_TYPES = {"marvin": MARVIN, "heliv": HELIV}
_DEFAULT_NAV = {"marvin": MARVIN_NAV, "heliv": HELIV_NAV}
_FIRE_CLEARANCE_M = 3.0  # no clutter within this distance of a fire's initial edge
_DISTRACTOR_CLEARANCE_M = 4.0
_HA_M2 = 10_000.0
_TEXTURE_MAX_PX = 2048  # 0.2 m texels over 400 m; GPU upload and ~0.7 s to synthesise

#: Ground-truth categories of geoms (:attr:`World.geom_category`).
CATEGORIES = (
    "other",
    "terrain",
    "vegetation",
    "building",
    "road_vehicle",
    "flame",
    "embers",
    "smoke",
    "distractor",
    "helicopter",
)


class WorldError(ValueError):
    """Invalid world configuration; the message names the input and the field."""


@dataclass(frozen=True)
class SunConfig:
    """Sun and air (SI units).

    Attributes:
        azimuth_deg: direction to the sun, degrees clockwise from north.
        elevation_deg: above the horizon, degrees.
        irradiance_w_m2: global horizontal-equivalent irradiance at normal incidence.
        air_temperature_k: near-ground air temperature.
    """

    azimuth_deg: float = 150.0
    elevation_deg: float = 50.0
    irradiance_w_m2: float = 800.0
    air_temperature_k: float = 295.0

    def __post_init__(self) -> None:
        if not (0.0 < self.elevation_deg <= 90.0):
            raise WorldError(f"sun.elevation_deg: must be in (0, 90], got {self.elevation_deg!r}")
        if not (math.isfinite(self.irradiance_w_m2) and self.irradiance_w_m2 >= 0.0):
            raise WorldError(f"sun.irradiance_w_m2: must be >= 0, got {self.irradiance_w_m2!r}")
        if not (math.isfinite(self.air_temperature_k) and self.air_temperature_k > 0.0):
            raise WorldError(f"sun.air_temperature_k: must be > 0, got {self.air_temperature_k!r}")

    @property
    def direction(self) -> np.ndarray:
        """(3,) unit vector from the ground towards the sun, world ENU."""
        az, el = math.radians(self.azimuth_deg), math.radians(self.elevation_deg)
        return np.array([math.sin(az) * math.cos(el), math.cos(az) * math.cos(el), math.sin(el)])


@dataclass(frozen=True)
class VehicleConfig:
    """One helicopter.

    Attributes:
        name: its name and namespace (``marvin`` gives ``marvin/uv``).
        kind: ``"marvin"`` (UV fire sensor) or ``"heliv"`` (IR + visual on a gimbal), or a
            :class:`scenes.helicopter.HelicopterType`.
        start_m: (3,) initial position, world metres.
        start_yaw_deg: initial heading, degrees counter-clockwise from east.
        payload: sensors and mounts.
        navigation: error model of its navigation solution (None: the kind's preset).
        turbulence_sigma_m_s: gust intensity it meets (per axis).
        turbulence_length_m: gust length scale.
    """

    name: str
    kind: str | HelicopterType
    start_m: tuple[float, float, float]
    start_yaw_deg: float = 0.0
    payload: PayloadConfig = field(default_factory=PayloadConfig)
    navigation: NavigationErrorModel | None = None
    turbulence_sigma_m_s: float = 0.8
    turbulence_length_m: float = 60.0

    def helicopter_type(self) -> HelicopterType:
        """The airframe type."""
        if isinstance(self.kind, HelicopterType):
            return self.kind
        try:
            return _VEHICLE_TYPES[self.kind]
        except KeyError:
            raise WorldError(
                f"vehicle {self.name!r}.kind: unknown {self.kind!r} (known: marvin, heliv)"
            ) from None


@dataclass(frozen=True)
class ClutterConfig:
    """Vegetation and objects placed by land cover.

    Attributes:
        density_scale: multiplies every class's tree and shrub density (0: none).
        max_instances: cap on trees + shrubs (the renderer's budget).
        buildings: ordinary buildings beside the road.
        road_vehicles: ordinary vehicles on the road.
    """

    density_scale: float = 1.0
    max_instances: int = 300
    buildings: int = 3
    road_vehicles: int = 1


@dataclass(frozen=True)
class WorldConfig:
    """Everything a world is built from (units in the names).

    Attributes:
        terrain: the DEM.
        land_cover: classes on the terrain's extent; None generates one from the seed.
        fires: fire sources.
        distractors: false-alarm sources.
        vehicles: helicopters.
        wind_m_s: (2,) mean wind, world ENU, m/s.
        sun: sun and air.
        clutter: vegetation and objects.
        texture_texels_per_m: ground texture resolution (capped at 2048 px a side).
        timestep_s: physics step.
        fire_cell_m: cell size of the fires' spread automata and footprints (at most
            ``base_rate * residence / 1.5``, :class:`scenes.fire_dynamics.CellularFireSpread`).
        fire_window_m: side of the square around its ignition in which a spreading fire can
            burn (its automaton's extent, cropped to the terrain; it stops at the edge).
        offscreen_px: (width, height) of the largest image any camera renders.
        antialias_samples: multisampling of the offscreen buffer. 0 by default: on the CPU
            renderer MuJoCo's 4x multisampling halves the frame rate (12 -> 23 frames/s at
            640 x 480), and the camera models apply their own optics blur (issue: sensors).
    """

    terrain: Terrain
    land_cover: LandCover | None = None
    fires: tuple[FireConfig, ...] = ()
    distractors: tuple[DistractorConfig, ...] = ()
    vehicles: tuple[VehicleConfig, ...] = ()
    wind_m_s: tuple[float, float] = (2.0, 1.0)
    sun: SunConfig = field(default_factory=SunConfig)
    clutter: ClutterConfig = field(default_factory=ClutterConfig)
    texture_texels_per_m: float = 5.0
    timestep_s: float = 0.01
    fire_cell_m: float = 1.0
    fire_window_m: float = 300.0
    offscreen_px: tuple[int, int] = (640, 480)
    antialias_samples: int = 0


def _inside(terrain: Terrain, xy: np.ndarray, margin_m: float = 0.0) -> bool:
    x0, x1, y0, y1 = terrain.extent_m
    return bool(x0 + margin_m <= xy[0] <= x1 - margin_m and y0 + margin_m <= xy[1] <= y1 - margin_m)


def validate_config(config: WorldConfig) -> None:
    """Check a world configuration before anything is built; raises :class:`WorldError`."""
    t = config.terrain
    if not isinstance(t, Terrain):
        raise WorldError(f"world.terrain: need a scenes.Terrain, got {type(t).__name__}")
    x0, x1, y0, y1 = t.extent_m
    if config.land_cover is not None:
        lc = config.land_cover
        if (lc.extent_m != t.extent_m) and not np.allclose(lc.extent_m, t.extent_m, atol=1e-6):
            raise WorldError(
                f"world.land_cover: extent {lc.extent_m} does not match the terrain's {t.extent_m}"
            )
    ids = set()
    for i, f in enumerate(config.fires):
        if f.fire_id in ids:
            raise WorldError(f"world.fires[{i}].fire_id: duplicate {f.fire_id!r}")
        ids.add(f.fire_id)
        if not _inside(t, np.asarray(f.centre_xy_m), 0.5 * f.diameter_m):
            raise WorldError(
                f"world.fires[{i}] ({f.fire_id!r}).centre_xy_m: {tuple(f.centre_xy_m)} lies "
                f"outside the terrain x {x0:g}..{x1:g}, y {y0:g}..{y1:g} m"
            )
    ids = set()
    for i, d in enumerate(config.distractors):
        if d.distractor_id in ids:
            raise WorldError(f"world.distractors[{i}].distractor_id: duplicate {d.distractor_id!r}")
        ids.add(d.distractor_id)
        if not _inside(t, np.asarray(d.xy_m)):
            raise WorldError(
                f"world.distractors[{i}] ({d.distractor_id!r}).xy_m: {tuple(d.xy_m)} lies outside "
                f"the terrain x {x0:g}..{x1:g}, y {y0:g}..{y1:g} m"
            )
    names = set()
    for i, v in enumerate(config.vehicles):
        if not v.name or "/" in v.name or v.name in names:
            raise WorldError(f"world.vehicles[{i}].name: empty, duplicate or with '/': {v.name!r}")
        names.add(v.name)
        v.helicopter_type()
        start = np.asarray(v.start_m, dtype=np.float64)
        if start.shape != (3,) or not np.all(np.isfinite(start)):
            raise WorldError(f"world.vehicles[{i}].start_m: need three finite numbers")
        if not _inside(t, start[:2]):
            raise WorldError(
                f"world.vehicles[{i}] ({v.name!r}).start_m: {tuple(start)} lies outside the "
                f"terrain x {x0:g}..{x1:g}, y {y0:g}..{y1:g} m"
            )
    wind = np.asarray(config.wind_m_s, dtype=np.float64)
    if wind.shape != (2,) or not np.all(np.isfinite(wind)):
        raise WorldError(f"world.wind_m_s: need two finite numbers, got {config.wind_m_s!r}")
    for name in ("texture_texels_per_m", "timestep_s", "fire_cell_m", "fire_window_m"):
        v = float(getattr(config, name))
        if not (math.isfinite(v) and v > 0):
            raise WorldError(f"world.{name}: must be finite and > 0, got {v!r}")
    cl = config.clutter
    if not (math.isfinite(cl.density_scale) and cl.density_scale >= 0.0):
        raise WorldError(f"world.clutter.density_scale: must be >= 0, got {cl.density_scale!r}")
    for name in ("max_instances", "buildings", "road_vehicles"):
        v = getattr(cl, name)
        if not (isinstance(v, int) and v >= 0):
            raise WorldError(f"world.clutter.{name}: must be an integer >= 0, got {v!r}")
    aa = config.antialias_samples
    if not (isinstance(aa, int) and 0 <= aa <= 16):
        raise WorldError(f"world.antialias_samples: must be an integer in 0..16, got {aa!r}")
    w, h = config.offscreen_px
    if not (int(w) == w and int(h) == h and w > 0 and h > 0):
        raise WorldError(f"world.offscreen_px: need two positive integers, got {(w, h)!r}")


@dataclass(frozen=True)
class VehicleTruth:
    """True state of one vehicle.

    Attributes:
        name: the vehicle.
        rotation: (3, 3) body-to-world rotation.
        position_m: (3,) world position.
        velocity_m_s: (3,) world velocity.
    """

    name: str
    rotation: np.ndarray
    position_m: np.ndarray
    velocity_m_s: np.ndarray


@dataclass(frozen=True)
class WorldTruth:
    """Ground truth at one time (see :meth:`World.truth`)."""

    time_s: float
    fires: tuple[FireTruth, ...]
    distractors: tuple[DistractorTruth, ...]
    vehicles: tuple[VehicleTruth, ...]


@dataclass(frozen=True)
class SensorPose:
    """A sensor pose in the fuser's convention (OpenCV sensor frame, world ENU).

    Attributes:
        rotation: (3, 3) sensor-to-world rotation.
        position_m: (3,) world position.
        covariance: (6, 6) of ``(dt, dtheta)`` world-frame errors (zeros for the true pose).
        time_s: time of validity.
    """

    rotation: np.ndarray
    position_m: np.ndarray
    covariance: np.ndarray
    time_s: float


class _StaticFootprint:
    """A fire that does not spread: its initial disk burns from ignition on, for ever."""

    def __init__(self, terrain: Terrain, cell_m: float) -> None:
        self.resolution_m = cell_m
        self._terrain = terrain
        self._cells = np.zeros((0, 2))
        self._centre = np.zeros(2)
        self._diameter = 0.0
        self._start = math.inf

    def ignite(self, xy_m, radius_m: float, time_s: float) -> int:
        """Light the disk; its flame-placement cells form a lattice centred on the fire."""
        self._centre = np.asarray(xy_m, dtype=np.float64)
        self._diameter = 2.0 * float(radius_m)
        self._start = float(time_s)
        h = min(self.resolution_m, self._diameter / 3.0)  # at least a 3 x 3 lattice across
        n = math.ceil(radius_m / h)
        offs = np.arange(-n, n + 1) * h
        gx, gy = np.meshgrid(offs, offs)
        inside = gx**2 + gy**2 <= radius_m**2
        self._cells = np.stack([gx[inside], gy[inside]], axis=1) + self._centre
        return int(inside.sum())

    def advance_to(self, time_s: float) -> None:
        del time_s

    def burning_cells_xy(self, time_s: float) -> np.ndarray:
        return self._cells if time_s >= self._start else np.zeros((0, 2))

    def state(self, time_s: float) -> FireState:
        """The exact disk: centre and area (the cells above only place the flames)."""
        area = math.pi * self._diameter**2 / 4.0 if time_s >= self._start else 0.0
        return FireState(
            time_s=float(time_s),
            centre_xy_m=self._centre.copy() if area > 0 else np.full(2, np.nan),
            burning_area_m2=area,
            equivalent_diameter_m=self._diameter if area > 0 else 0.0,
            burnt_area_m2=0.0,
            n_burning=len(self._cells) if area > 0 else 0,
        )

    def footprint(self, time_s: float, grid) -> np.ndarray:
        if time_s < self._start:
            return np.zeros(tuple(grid.shape), np.float32)
        return disk_footprint(
            tuple(self._centre), self._diameter, grid.origin_m, grid.resolution_m, grid.shape
        )


class World:
    """A built world (use :func:`build_world`): model, data, entities and ground truth."""

    def __init__(
        self,
        config: WorldConfig,
        spec: mujoco.MjSpec,
        land_cover: LandCover,
        fires: list[FireEntity],
        distractors: list[DistractorEntity],
        vehicles: dict[str, tuple[VehicleConfig, Helicopter]],
        rng: np.random.Generator,
        clutter_names: dict[str, list[str]],
        terrain: Terrain,
    ) -> None:
        self.config = config
        self.spec = spec
        self.terrain = terrain
        self.land_cover = land_cover
        self.fires = fires
        self.distractors = distractors
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        self.vehicles = {name: heli for name, (_, heli) in vehicles.items()}
        self._vehicle_configs = {name: cfg for name, (cfg, _) in vehicles.items()}
        for f in fires:
            f.bind(self.model)
        for d in distractors:
            d.bind(self.model)
        wind = np.array([*config.wind_m_s, 0.0])
        self._trajectories: dict[str, tuple[Trajectory, float] | None] = {}
        self._gimbal_targets: dict[str, np.ndarray | None] = {}
        self._turbulence: dict[str, Turbulence] = {}
        self._navigation: dict[str, NavigationEstimator] = {}
        self._hold: dict[str, tuple[np.ndarray, float]] = {}
        for name, (cfg, heli) in vehicles.items():
            heli.bind(self.model)
            start = np.asarray(cfg.start_m, dtype=np.float64)
            heli.set_state(self.data, start, math.radians(cfg.start_yaw_deg))
            self._trajectories[name] = None
            self._gimbal_targets[name] = None
            self._hold[name] = (start, math.radians(cfg.start_yaw_deg))
            self._turbulence[name] = Turbulence(
                rng.spawn(1)[0],
                sigma_m_s=np.array([1.0, 1.0, 0.5]) * cfg.turbulence_sigma_m_s,  # vertical: half
                length_scale_m=np.array([1.0, 1.0, 1.0 / 3.0]) * cfg.turbulence_length_m,
                airspeed_m_s=8.0,
                mean_wind_m_s=wind,
            )
            nav = cfg.navigation or _DEFAULT_NAV.get(heli.kind.name, MARVIN_NAV)
            self._navigation[name] = NavigationEstimator(nav, rng.spawn(1)[0])
        self._label_geoms(clutter_names)
        mujoco.mj_forward(self.model, self.data)
        self._update_fires()

    # ----------------------------------------------------------------- labels
    def _label_geoms(self, clutter_names: dict[str, list[str]]) -> None:
        m = self.model
        cat = np.zeros(m.ngeom, np.int8)
        entity = [""] * m.ngeom
        code = {c: i for i, c in enumerate(CATEGORIES)}

        def put(ids, category: str, name: str) -> None:
            for g in np.atleast_1d(ids):
                cat[int(g)] = code[category]
                entity[int(g)] = name

        put(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "terrain"), "terrain", "terrain")
        for category, names in clutter_names.items():
            for n in names:
                put(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, n), category, n)
        for f in self.fires:
            fid = f.config.fire_id
            put(f.geom_ids("core"), "flame", fid)
            put(f.geom_ids("flame"), "flame", fid)
            put(f.geom_ids("tip"), "flame", fid)
            put(f.geom_ids("ember"), "embers", fid)
            put(f.geom_ids("smoke"), "smoke", fid)
        for d in self.distractors:
            put(d.geom_ids(), "distractor", d.config.distractor_id)
        for name, heli in self.vehicles.items():
            put(heli.body_geom_ids(), "helicopter", name)
        cat.setflags(write=False)
        self.geom_category = cat
        self._geom_entity = entity

    def geom_label(self, geom_id: int) -> tuple[str, str]:
        """``(category, entity)`` of a geom: e.g. ``("flame", "f1")``, ``("terrain", ...)``."""
        return CATEGORIES[int(self.geom_category[geom_id])], self._geom_entity[geom_id]

    def category_mask(self, geom_ids: np.ndarray, *categories: str) -> np.ndarray:
        """Boolean mask of geom ids (e.g. a segmentation) that belong to the categories.

        Background (-1) is in no category.
        """
        codes = [CATEGORIES.index(c) for c in categories]
        ids = np.asarray(geom_ids)
        lut = np.isin(self.geom_category, codes)
        out = np.zeros(ids.shape, bool)
        valid = ids >= 0
        out[valid] = lut[ids[valid]]
        return out

    # ------------------------------------------------------------------- time
    @property
    def time_s(self) -> float:
        """Simulation time, seconds."""
        return float(self.data.time)

    def place_vehicle(self, vehicle: str, position_m: np.ndarray, yaw_rad: float) -> None:
        """Put ``vehicle`` level and at rest at a position and heading, hovering there."""
        heli = self._vehicle(vehicle)
        pos = np.asarray(position_m, dtype=np.float64)
        if pos.shape != (3,) or not np.all(np.isfinite(pos)) or not _inside(self.terrain, pos):
            raise WorldError(f"place_vehicle {vehicle!r}: position {pos} is not over the terrain")
        heli.set_state(self.data, pos, float(yaw_rad))
        mujoco.mj_forward(self.model, self.data)
        self._trajectories[vehicle] = None
        self._hold[vehicle] = (pos.copy(), float(yaw_rad))

    def set_trajectory(self, vehicle: str, trajectory: Trajectory | None) -> None:
        """Fly ``vehicle`` along ``trajectory`` (its time 0 is now); None: hover in place.

        Raises:
            WorldError: the trajectory leaves the terrain (checked every second of it).
        """
        heli = self._vehicle(vehicle)
        if trajectory is not None:
            times = np.append(np.arange(0.0, trajectory.duration_s, 1.0), trajectory.duration_s)
            xy = trajectory.sample_many(times)["position_m"][:, :2]
            x0, x1, y0, y1 = self.terrain.extent_m
            out = (xy[:, 0] < x0) | (xy[:, 0] > x1) | (xy[:, 1] < y0) | (xy[:, 1] > y1)
            if out.any():
                k = int(np.argmax(out))
                raise WorldError(
                    f"trajectory of {vehicle!r}: at t = {times[k]:g} s it is at "
                    f"({xy[k, 0]:.1f}, {xy[k, 1]:.1f}) m, outside the terrain x {x0:g}..{x1:g}, "
                    f"y {y0:g}..{y1:g} m"
                )
        if trajectory is None:
            self._hold[vehicle] = (heli.position_m(self.data), self._yaw(heli))
        self._trajectories[vehicle] = (trajectory, self.time_s) if trajectory else None

    def point_gimbal(self, vehicle: str, target_m: np.ndarray | None) -> None:
        """Keep ``vehicle``'s gimbal pointed at a world point (None: hold the last angles)."""
        self._vehicle(vehicle)
        self._gimbal_targets[vehicle] = None if target_m is None else np.asarray(target_m, float)

    def wind_m_s(self, vehicle: str, time_s: float | None = None) -> np.ndarray:
        """(3,) wind (mean plus gusts) that ``vehicle`` meets, world m/s."""
        t = self.time_s if time_s is None else time_s
        self._vehicle(vehicle)
        return self._turbulence[vehicle].velocity_m_s(t)

    def advance_to(self, time_s: float) -> None:
        """Step physics, fires and geometry to ``time_s`` (no-op if already there).

        The vehicles' references and gusts are tabulated for all the steps at once
        (:meth:`scenes.flight.Trajectory.sample_many`), so a step costs the controllers and
        ``mj_step`` only.
        """
        dt = float(self.model.opt.timestep)
        n = math.floor((time_s - self.data.time) / dt + 0.5)
        if n > 0:
            times = self.data.time + dt * np.arange(n)
            refs = {}
            for name in self.vehicles:
                wind = self._turbulence[name].velocity_m_s(times)
                traj = self._trajectories[name]
                if traj is None:
                    pos, yaw = self._hold[name]
                    refs[name] = (
                        np.broadcast_to(pos, (n, 3)),
                        np.zeros((n, 3)),
                        np.zeros((n, 3)),
                        np.full(n, yaw),
                        wind,
                    )
                else:
                    s = traj[0].sample_many(times - traj[1])
                    refs[name] = (
                        s["position_m"],
                        s["velocity_m_s"],
                        s["acceleration_m_s2"],
                        s["yaw_rad"],
                        wind,
                    )
            items = [
                (heli, refs[name], self._gimbal_targets[name])
                for name, heli in self.vehicles.items()
            ]
            for k in range(n):
                # mj_step1 brings positions, orientations and sensors to the current state, the
                # controllers act on it, mj_step2 integrates (MuJoCo's split step for control).
                mujoco.mj_step1(self.model, self.data)
                for heli, (pos, vel, acc, yaw, wind), target in items:
                    heli.control(self.data, pos[k], vel[k], acc[k], float(yaw[k]), wind[k], target)
                mujoco.mj_step2(self.model, self.data)
        self._update_fires()

    def _update_fires(self) -> None:
        t = self.time_s
        wind = np.array([*self.config.wind_m_s, 0.0])
        truths = []
        for f in self.fires:
            f.advance(t)
            truth = f.truth(t)
            f.update_geometry(self.model, t, wind, truth)
            truths.append(truth)
        self._fire_truths = (t, tuple(truths))  # what truth() returns until time moves
        mujoco.mj_forward(self.model, self.data)  # geoms, sites and cameras at the current state

    # ------------------------------------------------------------ ground truth
    def truth(self) -> WorldTruth:
        """Ground truth now.

        Fires, distractors (with their temperatures under this sun) and the vehicles' true
        states.
        """
        t = self.time_s
        sun = self.config.sun
        cached_t, fires = self._fire_truths
        if cached_t != t:
            fires = tuple(f.truth(t) for f in self.fires)
        return WorldTruth(
            time_s=t,
            fires=fires,
            distractors=tuple(
                d.truth(sun.air_temperature_k, sun.irradiance_w_m2, sun.elevation_deg)
                for d in self.distractors
            ),
            vehicles=tuple(
                VehicleTruth(
                    name,
                    h.rotation(self.data),
                    h.position_m(self.data),
                    h.velocity_m_s(self.data),
                )
                for name, h in self.vehicles.items()
            ),
        )

    def burning_footprint(self, grid, time_s: float | None = None) -> np.ndarray:
        """(ny, nx) float32 burning fraction of each cell of any grid, all fires together.

        The grid is duck-typed: ``origin_m``, ``resolution_m``, ``shape`` (e.g.
        ``fusion.GridGeometry``).
        """
        t = self.time_s if time_s is None else time_s
        out = np.zeros(tuple(grid.shape), np.float32)
        for f in self.fires:
            out += f.spread.footprint(t, grid)
        return np.minimum(out, 1.0)

    def check_grid(self, origin_m: Sequence[float], resolution_m: float, shape) -> None:
        """Raise :class:`WorldError` unless a fuser grid matches the terrain's DEM.

        It matches when it lies within the DEM's extent (beyond it the fuser would invent
        elevations) and its cells nest with the DEM's: one resolution is a whole multiple of
        the other and the grid's origin lies on the finer of the two lattices (so each grid cell
        covers whole DEM cells or the reverse, and footprints rasterise without slivers). The
        paper's field is a 1 m grid on a 2 m DEM.
        """
        res = float(resolution_m)
        dem = self.terrain.resolution_m
        fine = min(res, dem)
        ratio = max(res, dem) / fine
        if not (math.isfinite(res) and res > 0 and abs(ratio - round(ratio)) < 1e-6):
            raise WorldError(
                f"grid: resolution {resolution_m!r} m does not nest with the DEM resolution "
                f"{dem:g} m (one must be a whole multiple of the other)"
            )
        for axis, (g0, t0) in enumerate(zip(origin_m, self.terrain.origin_m, strict=True)):
            offset = (float(g0) - t0) / fine
            if abs(offset - round(offset)) > 1e-6:
                raise WorldError(
                    f"grid: origin {tuple(origin_m)} is off the {fine:g} m lattice of the DEM "
                    f"(origin {self.terrain.origin_m}) along {'xy'[axis]}"
                )
        x0, x1, y0, y1 = self.terrain.extent_m
        gx0, gy0 = float(origin_m[0]), float(origin_m[1])
        gx1 = gx0 + shape[1] * resolution_m
        gy1 = gy0 + shape[0] * resolution_m
        tol = 1e-6 + 1e-9 * max(abs(x1), abs(y1))
        if gx0 < x0 - tol or gy0 < y0 - tol or gx1 > x1 + tol or gy1 > y1 + tol:
            raise WorldError(
                f"grid: x {gx0:g}..{gx1:g}, y {gy0:g}..{gy1:g} m (resolution {resolution_m:g} m) "
                f"reaches beyond the terrain x {x0:g}..{x1:g}, y {y0:g}..{y1:g} m "
                f"(DEM resolution {self.terrain.resolution_m:g} m)"
            )

    # ---------------------------------------------------------------- sensors
    def _vehicle(self, name: str) -> Helicopter:
        try:
            return self.vehicles[name]
        except KeyError:
            raise WorldError(
                f"vehicle: no vehicle {name!r} (have {sorted(self.vehicles)})"
            ) from None

    def _yaw(self, heli: Helicopter) -> float:
        rot = heli.rotation(self.data)
        return math.atan2(rot[1, 0], rot[0, 0])

    def camera_id(self, vehicle: str, camera: str) -> int:
        """Model id of a vehicle's camera (``"ir"`` or ``"visual"``)."""
        heli = self._vehicle(vehicle)
        if camera not in heli.cameras:
            raise WorldError(f"vehicle {vehicle!r} has no camera {camera!r}")
        return heli.cameras[camera]

    def camera_intrinsics(self, vehicle: str, camera: str) -> CameraIntrinsics:
        """The intrinsics the renderer draws ``vehicle``'s camera with (the fuser's pinhole)."""
        self.camera_id(vehicle, camera)
        payload = self._vehicle_configs[vehicle].payload
        return getattr(payload, camera)

    def render(
        self,
        renderer: SceneRenderer,
        vehicle: str,
        camera: str,
        *,
        rgb: bool = True,
        depth: bool = False,
        segmentation: bool = False,
    ) -> Frame:
        """Render a vehicle's camera as it sees the world now.

        The vehicle's own body is left out of every pass. Smoke is translucent, so it tints the
        colour image and writes no depth; the segmentation leaves it out too, so that each
        pixel names the object it shows through the smoke (a flame stays a flame). Without
        the colour image, smoke is left out of every pass (it writes no depth), so depth and
        ids come from one render.
        """
        cam = self.camera_id(vehicle, camera)
        k = self.camera_intrinsics(vehicle, camera)
        if (renderer.width, renderer.height) != (k.width_px, k.height_px):
            raise WorldError(
                f"render: renderer is {renderer.width}x{renderer.height} but {vehicle}/{camera} "
                f"is {k.width_px}x{k.height_px}"
            )
        smoke = [f.geom_ids("smoke") for f in self.fires]
        smoke_ids = np.concatenate(smoke) if smoke else np.zeros(0, np.intp)
        body = self.vehicles[vehicle].body_geom_ids()
        if not rgb:
            return renderer.render(
                self.data,
                cam,
                rgb=False,
                depth=depth,
                segmentation=segmentation,
                hidden_geoms=np.concatenate([np.asarray(body, np.intp), smoke_ids]),
            )
        return renderer.render(
            self.data,
            cam,
            rgb=rgb,
            depth=depth,
            segmentation=segmentation,
            hidden_geoms=body,
            segmentation_hidden_geoms=smoke_ids if smoke_ids.size else None,
        )

    def uv_mount(self, vehicle: str) -> SensorMount:
        """Apertures and range of ``vehicle``'s UV fire sensor (its frame: site ``<name>/uv``)."""
        heli = self._vehicle(vehicle)
        if heli.uv_site < 0:
            raise WorldError(f"vehicle {vehicle!r} has no UV sensor")
        return self._vehicle_configs[vehicle].payload.uv_mount

    def sensor_pose_true(self, vehicle: str, sensor: str) -> SensorPose:
        """True pose of a sensor (``"uv"``, ``"ir"``, ``"visual"``) in the OpenCV convention."""
        heli = self._vehicle(vehicle)
        if sensor == "uv":
            if heli.uv_site < 0:
                raise WorldError(f"vehicle {vehicle!r} has no UV sensor")
            rot = self.data.site_xmat[heli.uv_site].reshape(3, 3).copy()
            pos = self.data.site_xpos[heli.uv_site].copy()
        else:
            rot, pos = camera_pose_cv(self.data, self.camera_id(vehicle, sensor))
        return SensorPose(rot, pos, np.zeros((6, 6)), self.time_s)

    def camera_angular_velocity(self, vehicle: str, camera: str) -> np.ndarray:
        """(3,) true angular velocity of a camera now, rad/s, in its own OpenCV axes.

        The rotational part of MuJoCo's ``cvel`` of the body that carries the camera (the
        gimbal's tilt stage: airframe and servo motion together), world axes, turned into
        the camera's (x right, y down, z along the optical axis). Motion blur reads it.
        """
        cam = self.camera_id(vehicle, camera)
        body = int(self.model.cam_bodyid[cam])
        omega_world = np.asarray(self.data.cvel[body][:3], dtype=np.float64)
        rot, _ = camera_pose_cv(self.data, cam)
        return rot.T @ omega_world

    def navigation_estimate(self, vehicle: str) -> NavigationEstimate:
        """What ``vehicle`` believes about its body pose now (with its 6x6 covariance)."""
        heli = self._vehicle(vehicle)
        return self._navigation[vehicle].estimate(
            self.time_s, heli.rotation(self.data), heli.position_m(self.data)
        )

    def sensor_pose_estimate(self, vehicle: str, sensor: str) -> SensorPose:
        """The sensor pose the fuser receives, with its covariance.

        The navigation estimate composed with the sensor's mount (known exactly: gimbal
        encoders), the covariance carried through.

        With body errors ``(dt, dtheta)`` (world frame) and a lever arm ``b`` from the body
        origin to the sensor, the sensor's position error is ``dt + dtheta x (R b)`` and its
        attitude error is ``dtheta``: ``J = [[I, -[R b]x], [0, I]]``, ``C_s = J C J^T``.
        """
        heli = self._vehicle(vehicle)
        true_sensor = self.sensor_pose_true(vehicle, sensor)
        r_body = heli.rotation(self.data)
        p_body = heli.position_m(self.data)
        est = self.navigation_estimate(vehicle)
        mount_rot = r_body.T @ true_sensor.rotation
        lever = r_body.T @ (true_sensor.position_m - p_body)
        rot = est.rotation @ mount_rot
        arm = est.rotation @ lever
        pos = est.position_m + arm
        jac = np.eye(6)
        jac[:3, 3:] = -np.array(
            [[0.0, -arm[2], arm[1]], [arm[2], 0.0, -arm[0]], [-arm[1], arm[0], 0.0]]
        )
        return SensorPose(rot, pos, jac @ est.covariance @ jac.T, self.time_s)


# ----------------------------------------------------------------------- building
def _sky_and_light(spec: mujoco.MjSpec, sun: SunConfig) -> None:
    spec.add_texture(
        name="sky",
        type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
        rgb1=[0.45, 0.62, 0.85],
        rgb2=[0.9, 0.93, 0.97],
        width=256,
        height=256,
    )
    spec.visual.headlight.active = 0
    spec.visual.headlight.ambient = [0.0, 0.0, 0.0]
    spec.visual.headlight.diffuse = [0.0, 0.0, 0.0]
    direction = -sun.direction
    spec.worldbody.add_light(
        name="sun",
        type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
        pos=(sun.direction * 1000.0).tolist(),
        dir=direction.tolist(),
        castshadow=False,  # module docstring: shadows cost 2.5x the frame on the CPU renderer
        diffuse=[0.75, 0.73, 0.68],
        ambient=[0.38, 0.4, 0.45],
        specular=[0.1, 0.1, 0.1],
    )


def _ground(spec: mujoco.MjSpec, terrain: Terrain, land_cover: LandCover, config, rng) -> None:
    texture = ground_texture(  # spans the heightfield (the sample centres), as MuJoCo maps it
        land_cover,
        rng,
        texels_per_m=config.texture_texels_per_m,
        max_size_px=_TEXTURE_MAX_PX,
        extent_m=heightfield_extent_m(terrain),
    )
    h, w = texture.shape[:2]
    tex = spec.add_texture(
        name="ground", type=mujoco.mjtTexture.mjTEXTURE_2D, width=w, height=h, nchannel=3
    )
    tex.data = np.ascontiguousarray(texture).tobytes()  # row 0 = north, as MuJoCo maps it
    mat = spec.add_material(name="ground", specular=0.05, shininess=0.0, reflectance=0.0)
    mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "ground"
    mat.texrepeat = [1, 1]
    mat.texuniform = False
    geom = add_heightfield(spec, terrain, "terrain")
    geom.material = "ground"
    geom.contype, geom.conaffinity = 0, 0


def _place_clutter(
    spec: mujoco.MjSpec,
    config: WorldConfig,
    terrain: Terrain,
    land_cover: LandCover,
    library: meshes.MeshLibrary,
    rng: np.random.Generator,
) -> dict[str, list[str]]:
    """Trees and shrubs by land-cover density, buildings and vehicles by the road."""
    cl = config.clutter
    names: dict[str, list[str]] = {"vegetation": [], "building": [], "road_vehicle": []}
    keep_out = [
        (np.asarray(f.centre_xy_m, float), 0.5 * f.diameter_m + _FIRE_CLEARANCE_M)
        for f in config.fires
    ]
    keep_out += [
        (np.asarray(d.xy_m, float), 0.5 * d.size + _DISTRACTOR_CLEARANCE_M)
        for d in config.distractors
    ]

    def clear(xy: np.ndarray, radius: float) -> np.ndarray:
        ok = np.ones(len(xy), bool)
        for c, r in keep_out:
            ok &= np.hypot(xy[:, 0] - c[0], xy[:, 1] - c[1]) > r + radius
        return ok

    x0, x1, y0, y1 = terrain.extent_m
    area_ha = (x1 - x0) * (y1 - y0) / _HA_M2
    cls_trees = np.array([SURFACES[c].tree_density_per_ha for c in LandCoverClass])
    cls_shrubs = np.array([SURFACES[c].shrub_density_per_ha for c in LandCoverClass])
    peak = max(float(cls_trees.max() + cls_shrubs.max()), 1e-9) * cl.density_scale
    n_candidates = rng.poisson(peak * area_ha) if peak > 0 else 0
    xy = rng.uniform([x0, y0], [x1, y1], (n_candidates, 2))
    cls = land_cover.class_at(xy).astype(np.intp)
    trees = cls_trees[cls] * cl.density_scale
    shrubs = cls_shrubs[cls] * cl.density_scale
    u = rng.uniform(0.0, peak, n_candidates)  # thinning: keep with probability density / peak
    kind = np.where(u < trees, 1, np.where(u < trees + shrubs, 2, 0))
    keep = (kind > 0) & clear(xy, 2.0)
    idx = np.flatnonzero(keep)[: cl.max_instances]
    no_fire_colour = {
        "foliage_autumn": "foliage",
        "roof_red": "roof",
        "car_body_orange": "car_body",
    }
    for j, i in enumerate(idx):
        if kind[i] == 1:
            k = "conifer" if rng.random() < 0.5 else "broadleaf"
        else:
            k = "shrub"
        variants = library.variants(k)
        v = int(rng.integers(len(variants)))
        z = float(terrain.elevation_at(xy[i][None])[0]) - 0.1  # sink the base into slopes
        geoms = library.instance(
            spec.worldbody,
            k,
            v,
            [float(xy[i, 0]), float(xy[i, 1]), z],
            float(rng.uniform(0, 2 * math.pi)),
            f"veg{j:04d}_",
            material_swap=no_fire_colour,
        )
        names["vegetation"] += [g.name for g in geoms]
    # Buildings and vehicles along the road (or anywhere flat when there is no road).
    road = np.argwhere(land_cover.classes == LandCoverClass.ROAD)
    res = land_cover.resolution_m
    ox, oy = land_cover.origin_m
    road_xy = np.stack([ox + (road[:, 1] + 0.5) * res, oy + (road[:, 0] + 0.5) * res], 1)
    for j in range(cl.road_vehicles):
        if len(road_xy) == 0:
            break
        p = road_xy[int(rng.integers(len(road_xy)))]
        if not clear(p[None], 3.0)[0]:
            continue
        z = float(terrain.elevation_at(p[None])[0])
        variants = library.variants("vehicle")
        geoms = library.instance(
            spec.worldbody,
            "vehicle",
            int(rng.integers(len(variants))),
            [float(p[0]), float(p[1]), z],
            float(rng.uniform(0, 2 * math.pi)),
            f"car{j:02d}_",
            material_swap=no_fire_colour,
        )
        names["road_vehicle"] += [g.name for g in geoms]
    placed = 0
    for _ in range(cl.buildings * 20):
        if placed >= cl.buildings:
            break
        if len(road_xy):
            p = road_xy[int(rng.integers(len(road_xy)))] + rng.normal(0.0, 15.0, 2)
        else:
            p = rng.uniform([x0, y0], [x1, y1])
        if not _inside(terrain, p, 15.0) or not clear(p[None], 10.0)[0]:
            continue
        c = int(land_cover.class_at(p[None])[0])
        if c in (LandCoverClass.ROAD, LandCoverClass.WATER, LandCoverClass.ROCK):
            continue
        z = float(terrain.elevation_at(p[None])[0]) - 0.3
        variants = library.variants("building")
        geoms = library.instance(
            spec.worldbody,
            "building",
            int(rng.integers(len(variants))),
            [float(p[0]), float(p[1]), z],
            float(rng.uniform(0, math.pi)),
            f"building{placed:02d}_",
            material_swap=no_fire_colour,
        )
        names["building"] += [g.name for g in geoms]
        placed += 1
    return names


def _nearest_fuel(
    land_cover: LandCover, fuel: np.ndarray, xy_m: tuple[float, float], radius_m: float
) -> tuple[float, float] | None:
    """Centre of the cell with fuel nearest ``xy_m`` within ``radius_m`` (None: there is none)."""
    if radius_m <= 0.0:
        return None
    res = land_cover.resolution_m
    x0, y0 = land_cover.origin_m
    ny, nx = land_cover.shape
    xy = np.asarray(xy_m, float)
    c0, c1 = (math.floor((xy[0] - radius_m - x0) / res), math.floor((xy[0] + radius_m - x0) / res))
    r0, r1 = (math.floor((xy[1] - radius_m - y0) / res), math.floor((xy[1] + radius_m - y0) / res))
    c0, r0, c1, r1 = max(c0, 0), max(r0, 0), min(c1, nx - 1), min(r1, ny - 1)
    if c0 > c1 or r0 > r1:
        return None
    rows, cols = np.mgrid[r0 : r1 + 1, c0 : c1 + 1]
    cx = x0 + (cols + 0.5) * res
    cy = y0 + (rows + 0.5) * res
    d2 = (cx - xy[0]) ** 2 + (cy - xy[1]) ** 2
    ok = (fuel[land_cover.classes[r0 : r1 + 1, c0 : c1 + 1]] > 0.0) & (d2 <= radius_m**2)
    if not ok.any():
        return None
    k = int(np.argmin(np.where(ok, d2, np.inf)))  # first in row-major order on a tie
    return (float(cx.flat[k]), float(cy.flat[k]))


def build_world(config: WorldConfig, rng: np.random.Generator) -> World:
    """Validate ``config`` and build the world (seeded: same config and seed, same world).

    Child random streams (``rng.spawn``) go to the land cover, the texture, the clutter, each
    fire, each distractor and each vehicle's turbulence and navigation, so adding an entity
    does not change the others' randomness.
    """
    validate_config(config)
    streams = iter(rng.spawn(6))
    rng_cover, rng_texture, rng_clutter, rng_fire, rng_distract, rng_vehicle = streams
    if config.land_cover is None:
        terrain, land_cover = generate_ground(config.terrain, rng_cover)
    else:
        terrain, land_cover = config.terrain, config.land_cover
    fuel = np.array([SURFACES[c].fuel_spread_factor for c in LandCoverClass])  # class -> fuel
    placed_fires = []
    for i, f_cfg in enumerate(config.fires):  # before any geometry: a clear error, nothing built
        c = LandCoverClass(int(land_cover.class_at(np.asarray(f_cfg.centre_xy_m, float))))
        if f_cfg.spread and fuel[c] <= 0.0:
            moved = _nearest_fuel(land_cover, fuel, f_cfg.centre_xy_m, f_cfg.fuel_search_m)
            if moved is None:
                raise WorldError(
                    f"world.fires[{i}] ({f_cfg.fire_id!r}): a spreading fire at "
                    f"{tuple(f_cfg.centre_xy_m)} lies on {c.name.lower()}, which does not burn, "
                    f"and no cell with fuel lies within its fuel_search_m "
                    f"({f_cfg.fuel_search_m:g} m)"
                )
            f_cfg = dataclasses.replace(f_cfg, centre_xy_m=moved)
        placed_fires.append(f_cfg)
    config = dataclasses.replace(config, fires=tuple(placed_fires))
    spec = mujoco.MjSpec()
    spec.modelname = "firebench_world"
    spec.option.timestep = config.timestep_s
    spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT  # vehicles fly; nothing lands
    spec.visual.global_.offwidth = int(config.offscreen_px[0])
    spec.visual.global_.offheight = int(config.offscreen_px[1])
    spec.visual.quality.shadowsize = 0
    spec.visual.quality.offsamples = int(config.antialias_samples)
    spec.stat.extent = float(max(terrain.extent_m[1] - terrain.extent_m[0], 1.0))
    _sky_and_light(spec, config.sun)
    _ground(spec, terrain, land_cover, config, rng_texture)
    materials = meshes.add_default_materials(spec, prefix="mat_")
    flame = spec.add_material(name="flame", emission=1.0, specular=0.0, shininess=0.0)
    flame.rgba = [1.0, 0.6, 0.1, 1.0]
    library = meshes.MeshLibrary.build(spec, rng_clutter, materials)
    clutter_names = _place_clutter(spec, config, terrain, land_cover, library, rng_clutter)
    fires = []
    for f_cfg, f_rng in zip(config.fires, rng_fire.spawn(len(config.fires)), strict=True):
        if f_cfg.spread:
            spread = CellularFireSpread(
                _window(terrain, f_cfg.centre_xy_m, 0.5 * config.fire_window_m),
                f_rng.spawn(1)[0],
                cell_m=config.fire_cell_m,
                fuel_factor=lambda xy, lc=land_cover, fu=fuel: _fuel_at(lc, fu, xy),
                wind_m_s=tuple(config.wind_m_s),
            )
        else:
            spread = _StaticFootprint(terrain, config.fire_cell_m)
        fire = FireEntity(f_cfg, spread, terrain.elevation_at, f_rng)
        fire.build(spec, "flame")
        fires.append(fire)
    distractors = []
    for d_cfg, d_rng in zip(
        config.distractors, rng_distract.spawn(len(config.distractors)), strict=True
    ):
        xy = np.asarray(d_cfg.xy_m, float)
        z = float(terrain.elevation_at(xy[None])[0])
        ring = np.linspace(0.0, 2.0 * math.pi, 16, endpoint=False)
        r = 0.5 * d_cfg.size * np.array([[0.0], [0.5], [1.0]])  # the footprint's circumcircle
        pts = xy + np.stack([r * np.cos(ring), r * np.sin(ring)], -1).reshape(-1, 2)
        under = terrain.elevation_at(pts)
        d = DistractorEntity(d_cfg, z, d_rng, (float(under.min()), float(under.max())))
        d.build(spec, materials)
        distractors.append(d)
    vehicles = {}
    for v_cfg in config.vehicles:
        kind = v_cfg.helicopter_type()
        child = _build_helicopter(kind, v_cfg.payload)
        spec.attach(child, prefix=f"{v_cfg.name}/", frame=spec.worldbody.add_frame())
        vehicles[v_cfg.name] = (v_cfg, Helicopter(kind, f"{v_cfg.name}/"))
    return World(
        config, spec, land_cover, fires, distractors, vehicles, rng_vehicle, clutter_names, terrain
    )


def generate_ground(terrain: Terrain, rng: np.random.Generator) -> tuple[Terrain, LandCover]:
    """A seeded land cover for a DEM, and the DEM with its water bodies leveled.

    What :func:`build_world` does when the configuration has no land cover; call it first to
    place entities by land cover (then pass both in the configuration).
    """
    land_cover = generate_land_cover(terrain, rng)
    return level_water(terrain, land_cover), land_cover


def level_water(terrain: Terrain, land_cover: LandCover) -> Terrain:
    """The terrain with every connected water body flattened to one level.

    A generated land cover puts water in the lowest smoothed basins, whose raw elevations still
    vary; a lake's surface is level, so each 8-connected water body is set to the median
    elevation of its cells (filling the deepest, lowering the shore by the same amount). The
    world renders and hands to the fuser this leveled DEM (:attr:`World.terrain`).
    """
    water = land_cover.rasterise(terrain.origin_m, terrain.resolution_m, terrain.shape)
    water = (water == LandCoverClass.WATER).astype(np.uint8)
    if not water.any():
        return terrain
    n, labels = cv2.connectedComponents(water, connectivity=8)
    z = terrain.elevation_m.copy()
    for k in range(1, n):
        cells = labels == k
        z[cells] = float(np.median(z[cells]))
    return Terrain(z, terrain.resolution_m, terrain.origin_m)


def _window(terrain: Terrain, centre_xy_m, half_m: float) -> Terrain:
    """The DEM's cells within ``half_m`` of a point (at least 2 x 2), as a smaller Terrain."""
    ny, nx = terrain.shape
    res = terrain.resolution_m
    col = (float(centre_xy_m[0]) - terrain.origin_m[0]) / res
    row = (float(centre_xy_m[1]) - terrain.origin_m[1]) / res
    half = half_m / res
    c0, c1 = max(int(col - half), 0), min(math.ceil(col + half), nx)
    r0, r1 = max(int(row - half), 0), min(math.ceil(row + half), ny)
    c1, r1 = max(c1, c0 + 2), max(r1, r0 + 2)
    origin = (terrain.origin_m[0] + c0 * res, terrain.origin_m[1] + r0 * res)
    return Terrain(terrain.elevation_m[r0:r1, c0:c1], res, origin)


def _fuel_at(land_cover: LandCover, fuel: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """Fuel spread factor at world points (N, 2), from the land-cover class there."""
    return fuel[land_cover.class_at(np.asarray(xy, dtype=np.float64)).astype(np.intp)]
