"""Fire sources: one entity that every modality sees.

A fire has a burning footprint (a disk of diameter ``D`` that may spread as a cellular
automaton, :mod:`scenes.fire_dynamics`), and from it:

* **Flames** for the cameras: a pool of flame "tongues", each three emissive ellipsoids - a
  yellow-white core at the base, an orange body, a red tip - whose heights and brightness
  flicker with the fire's puffing process (``f ~ 1.5 / sqrt(D)`` Hz) and which are spread over
  the burning cells as the fire grows. An ember bed (dark-red emissive discs) lies under them.
* **Smoke** for occlusion: a pool of grey, semi-transparent puffs born above the flames that
  rise with the plume and drift with the wind, growing and fading.
* **Physics** for the IR and UV sensors (pure functions below): flame height from the heat
  release rate (Heskestad's correlation), a temperature profile from ~1100 degC at the base to
  ~300 degC at the tips, an emissivity that grows with flame thickness
  ``eps = 1 - exp(-kappa L)``, and a UV radiant intensity proportional to the radiated power.

MuJoCo models are static once compiled, so the geometry is pre-allocated: :func:`add_fire` adds
the pools (named ``fire/<id>/...``) and :class:`FireEntity` moves, sizes and colours them
through the model arrays (``geom_pos``, ``geom_size``, ``geom_rgba``) at each update. Unused
pool geoms are hidden (zero alpha: MuJoCo leaves them out of renders) and parked 1 km below
the terrain (MuJoCo's ray casts test a material's alpha, not the geom's, so a ray from above
meets the terrain first; casts that must ignore them filter on the geom alpha).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from scenes.fire_dynamics import CellularFireSpread, FlickerProcess

_HESKESTAD_A = 0.235  # m kW^-2/5, flame height L = 0.235 Q^(2/5) - 1.02 D (Heskestad 1983)
_HESKESTAD_B = 1.02
_RADIANT_FRACTION = 0.3  # share of the heat release radiated (typical of vegetation fires)
_UV_BAND_FRACTION = 2e-4  # share of the radiated power in the 185-260 nm band (assumption)
_PLUME_RISE_M_S = 2.5  # smoke puff rise speed above the flames
_SMOKE_LIFETIME_S = 8.0
_SMOKE_ALPHA = 0.45
_PARK_Z_M = -1000.0  # where hidden pool geoms wait
_FLAME_GROUP = 1
#: Geom group of smoke: ray casts (the UV detector) can test it apart from solid geometry;
#: :class:`scenes.render.SceneRenderer` enables it, so cameras see the smoke.
SMOKE_GROUP = 3
_CORE_RGBA = (1.0, 0.96, 0.78)
_BODY_RGBA = (1.0, 0.56, 0.12)
_TIP_RGBA = (0.92, 0.26, 0.06)
_EMBER_RGBA = (0.55, 0.08, 0.02)
# The renderer adds the sun's ambient and diffuse light (0.38 + 0.75) to a material's emission
# (1), so an emissive colour can come out ~2x brighter and saturate orange into yellow; the
# flame body and tips are scaled down by this to keep their hue (the core is meant to saturate).
_LIT_GAIN = 1.6
_MIN_DIAMETER_M = 0.05  # smaller fires are below the flicker model's range and any sensor's


class FireError(ValueError):
    """Invalid fire configuration; the message names the fire and the field."""


def flame_height_m(heat_release_kw: float, diameter_m: float) -> float:
    """Mean flame height of a fire (Heskestad's correlation), at least 0.3 D, metres."""
    q = max(float(heat_release_kw), 0.0)
    return max(_HESKESTAD_A * q**0.4 - _HESKESTAD_B * diameter_m, 0.3 * diameter_m)


def flame_temperature_k(
    height_fraction: np.ndarray, base_temperature_k: float, tip_temperature_k: float
) -> np.ndarray:
    """Flame temperature along the flame, kelvin (linear in height; 0 = base, 1 = tip)."""
    z = np.clip(np.asarray(height_fraction, dtype=np.float64), 0.0, 1.0)
    return base_temperature_k + (tip_temperature_k - base_temperature_k) * z


def flame_emissivity(thickness_m: np.ndarray, absorption_per_m: float) -> np.ndarray:
    """Grey-body emissivity of a flame of the given thickness: ``1 - exp(-kappa L)``."""
    return 1.0 - np.exp(-absorption_per_m * np.maximum(np.asarray(thickness_m, np.float64), 0.0))


def uv_radiant_intensity_w_sr(heat_release_kw: float) -> float:
    """Solar-blind UV (185-260 nm) radiant intensity of a fire, W/sr (isotropic)."""
    return _UV_BAND_FRACTION * _RADIANT_FRACTION * heat_release_kw * 1e3 / (4.0 * math.pi)


@dataclass(frozen=True)
class FireConfig:
    """One fire source (SI units; temperatures in kelvin).

    Attributes:
        fire_id: name (letters, digits, ``_`` and ``-``).
        centre_xy_m: (2,) world ENU position of the ignition, metres.
        diameter_m: initial burning diameter, metres.
        start_s: ignition time, seconds.
        spread: whether the fire spreads (cellular automaton driven by wind, slope, fuel).
        heat_release_kw_m2: heat release rate per burning area (shrubs ~ 500-1000).
        base_temperature_k: flame temperature at the base (~1100 degC).
        tip_temperature_k: at the tips (~300 degC).
        absorption_per_m: flame absorption coefficient for the emissivity, 1/m.
        max_tongues: flame tongues in the pool (the geometry budget of this fire).
        smoke_puffs: smoke puffs in the pool (0: no smoke).
        fuel_search_m: for a spreading fire whose centre lies on ground without fuel (water,
            bare soil, rock, road), how far :func:`scenes.build_world` may move the ignition
            to the nearest cell with fuel, metres (0: such a fire is an error). A seeded land
            cover moves water and bare soil from seed to seed, while an ignition needs fuel;
            the world's ground truth carries the position actually used.
    """

    fire_id: str
    centre_xy_m: tuple[float, float]
    diameter_m: float = 1.0
    start_s: float = 0.0
    spread: bool = False
    heat_release_kw_m2: float = 600.0
    base_temperature_k: float = 1373.15
    tip_temperature_k: float = 573.15
    absorption_per_m: float = 0.8
    max_tongues: int = 10
    smoke_puffs: int = 6
    fuel_search_m: float = 0.0

    def __post_init__(self) -> None:
        fid = self.fire_id
        if not fid or not all(ch.isalnum() or ch in "_-" for ch in fid):
            raise FireError(f"fire.fire_id: must be letters, digits, '_' or '-', got {fid!r}")
        xy = np.asarray(self.centre_xy_m, dtype=np.float64)
        if xy.shape != (2,) or not np.all(np.isfinite(xy)):
            raise FireError(f"fire {fid!r}.centre_xy_m: need two finite numbers, got {xy}")
        for name in (
            "diameter_m",
            "heat_release_kw_m2",
            "base_temperature_k",
            "tip_temperature_k",
            "absorption_per_m",
        ):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v > 0.0):
                raise FireError(f"fire {fid!r}.{name}: must be finite and > 0, got {v!r}")
        if self.diameter_m < _MIN_DIAMETER_M:
            raise FireError(
                f"fire {fid!r}.diameter_m: must be >= {_MIN_DIAMETER_M} m, got {self.diameter_m!r}"
            )
        if not math.isfinite(self.start_s):
            raise FireError(f"fire {fid!r}.start_s: must be finite, got {self.start_s!r}")
        if self.tip_temperature_k > self.base_temperature_k:
            raise FireError(f"fire {fid!r}: tip_temperature_k exceeds base_temperature_k")
        if self.max_tongues < 1 or self.smoke_puffs < 0:
            raise FireError(f"fire {fid!r}: max_tongues must be >= 1 and smoke_puffs >= 0")
        if not (math.isfinite(self.fuel_search_m) and self.fuel_search_m >= 0.0):
            raise FireError(
                f"fire {fid!r}.fuel_search_m: must be finite and >= 0, got {self.fuel_search_m!r}"
            )


@dataclass(frozen=True)
class FireTruth:
    """Ground truth of one fire at one time.

    Attributes:
        fire_id: the fire's name.
        burning: whether any cell burns.
        centre_m: (3,) area-weighted centre of the burning footprint on the terrain, world m.
        area_m2: burning area.
        diameter_m: equivalent diameter ``sqrt(4 A / pi)``.
        flame_height_m: mean flame height (Heskestad), metres.
        heat_release_kw: total heat release rate.
        uv_radiant_intensity_w_sr: solar-blind UV radiant intensity.
        flame_emissivity: of a flame as thick as the fire's diameter.
    """

    fire_id: str
    burning: bool
    centre_m: np.ndarray
    area_m2: float
    diameter_m: float
    flame_height_m: float
    heat_release_kw: float
    uv_radiant_intensity_w_sr: float
    flame_emissivity: float


class FireEntity:
    """A fire in a world: its dynamics, its flame/smoke geometry, and its ground truth.

    Args:
        config: the fire.
        spread: its cellular automaton (ignited at ``config.start_s``); shared layout with the
            terrain.
        elevation_at: callable ``(N, 2) -> (N,)`` terrain heights, metres.
        rng: the fire's random stream (flicker, tongue layout).
    """

    def __init__(self, config: FireConfig, spread: CellularFireSpread, elevation_at, rng):
        self.config = config
        self.spread = spread
        self._elevation_at = elevation_at
        self._rng = rng
        self._ignited = False
        # One unit process (D = 1 m, 1.5 Hz) read at a warped time whose rate is
        # f(D(t)) / f(1 m) = 1 / sqrt(D(t)): the puffing frequency follows the fire as it grows.
        self._flicker = FlickerProcess(1.0, rng)
        self._phase_s = 0.0
        self._phase_at_s = config.start_s
        n = config.max_tongues
        self._tongue_offset = rng.uniform(0.0, 1.0, (n, 2))  # jitter within a cell
        self._tongue_phase = rng.uniform(0.0, 100.0, n)  # each tongue its own flicker phase
        self._smoke_phase = np.arange(config.smoke_puffs) / max(config.smoke_puffs, 1)
        self._geoms: dict[str, np.ndarray] = {}
        self._layout: tuple[np.ndarray, np.ndarray, float, np.ndarray] | None = None
        self._truth_cache: tuple[float, bool, FireTruth] | None = None

    @property
    def prefix(self) -> str:
        """Name prefix of this fire's geoms."""
        return f"fire/{self.config.fire_id}/"

    def build(self, spec: mujoco.MjSpec, flame_material: str) -> None:
        """Add the geometry pools to the world spec (all hidden until the fire burns)."""
        p = self.prefix
        body = spec.worldbody

        def add(name: str, gtype, rgba, material=None, group=_FLAME_GROUP):
            g = body.add_geom(name=f"{p}{name}", type=gtype, size=[0.1, 0.1, 0.1])
            g.pos = [0.0, 0.0, _PARK_Z_M]
            g.rgba = [*rgba[:3], 0.0]
            g.contype, g.conaffinity, g.group = 0, 0, group
            if material:
                g.material = material
            return g

        ell = mujoco.mjtGeom.mjGEOM_ELLIPSOID
        for i in range(self.config.max_tongues):
            add(f"core{i}", ell, _CORE_RGBA, flame_material)
            add(f"flame{i}", ell, _BODY_RGBA, flame_material)
            add(f"tip{i}", ell, _TIP_RGBA, flame_material)
            add(f"ember{i}", mujoco.mjtGeom.mjGEOM_CYLINDER, _EMBER_RGBA, flame_material)
        for i in range(self.config.smoke_puffs):
            add(f"smoke{i}", ell, (0.42, 0.42, 0.44), group=SMOKE_GROUP)

    def bind(self, model: mujoco.MjModel) -> None:
        """Resolve the pool geoms' ids in the compiled model."""

        def ids(kind: str, n: int) -> np.ndarray:
            out = [
                mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"{self.prefix}{kind}{i}")
                for i in range(n)
            ]
            if min(out, default=0) < 0:
                raise FireError(f"fire {self.config.fire_id!r}: geometry missing from the model")
            return np.array(out, dtype=np.int32)

        n = self.config.max_tongues
        self._geoms = {
            "core": ids("core", n),
            "flame": ids("flame", n),
            "tip": ids("tip", n),
            "ember": ids("ember", n),
            "smoke": ids("smoke", self.config.smoke_puffs),
        }

    def geom_ids(self, kind: str | None = None) -> np.ndarray:
        """Ids of this fire's geoms: one pool or all of them.

        Args:
            kind: ``"core"``, ``"flame"``, ``"tip"``, ``"ember"``, ``"smoke"`` or None (all).
        """
        if kind is not None:
            return self._geoms[kind]
        return np.concatenate(list(self._geoms.values()))

    def tongue_layout(self) -> tuple[np.ndarray, np.ndarray, float, np.ndarray] | None:
        """The tongues as last placed: ``(xy (n, 2), base z (n,), radius, lean (2,))``, or None.

        Positions without flicker (the flame volume of :mod:`scenes.flame_field` makes its
        own); None while nothing burns.
        """
        return self._layout

    def advance(self, time_s: float) -> None:
        """Advance the fire's dynamics to ``time_s`` (ignites it at ``start_s``)."""
        cfg = self.config
        if not self._ignited and time_s >= cfg.start_s:
            self.spread.ignite(np.asarray(cfg.centre_xy_m), 0.5 * cfg.diameter_m, cfg.start_s)
            self._ignited = True
        if self._ignited:
            self.spread.advance_to(time_s)

    def truth(self, time_s: float) -> FireTruth:
        """Ground truth at ``time_s`` (after :meth:`advance`; the last one is cached)."""
        cached = self._truth_cache
        if cached is not None and cached[0] == time_s and cached[1] == self._ignited:
            return cached[2]
        out = self._truth(time_s)
        self._truth_cache = (time_s, self._ignited, out)
        return out

    def _truth(self, time_s: float) -> FireTruth:
        cfg = self.config
        area, centre_xy = 0.0, np.asarray(cfg.centre_xy_m, dtype=np.float64)
        if self._ignited:
            state = self.spread.state(time_s)  # area-weighted centre of the burning cells
            area = float(state.burning_area_m2)
            if area > 0:
                centre_xy = np.asarray(state.centre_xy_m, dtype=np.float64)
        centre = np.array([*centre_xy, float(self._elevation_at(centre_xy[None])[0])])
        centre.setflags(write=False)  # the truth is cached: shared, never edited
        diameter = math.sqrt(4.0 * area / math.pi)
        q = cfg.heat_release_kw_m2 * area
        return FireTruth(
            fire_id=cfg.fire_id,
            burning=area > 0,
            centre_m=centre,
            area_m2=area,
            diameter_m=diameter,
            flame_height_m=flame_height_m(q, diameter) if area > 0 else 0.0,
            heat_release_kw=q,
            uv_radiant_intensity_w_sr=uv_radiant_intensity_w_sr(q),
            flame_emissivity=float(flame_emissivity(diameter, cfg.absorption_per_m)),
        )

    def update_geometry(
        self, model: mujoco.MjModel, time_s: float, wind_m_s: np.ndarray, truth: FireTruth
    ) -> None:
        """Place, size and colour the pools for ``time_s`` (flicker, spread, smoke drift)."""
        g = self._geoms
        cells = self.spread.burning_cells_xy(time_s) if truth.burning else np.zeros((0, 2))
        n_pool = self.config.max_tongues
        for kind in ("core", "flame", "tip", "ember"):
            model.geom_rgba[g[kind], 3] = 0.0
            model.geom_pos[g[kind], 2] = _PARK_Z_M
        if cells.shape[0] == 0:
            self._layout = None
            for kind in ("smoke",):
                model.geom_rgba[g[kind], 3] = 0.0
                model.geom_pos[g[kind], 2] = _PARK_Z_M
            return
        # Tongues: one per burning cell while the pool lasts, else spread evenly over them.
        n = min(n_pool, cells.shape[0])
        pick = np.linspace(0, cells.shape[0] - 1, n).round().astype(np.intp)
        cell = self.spread.resolution_m
        area_per_tongue = truth.area_m2 / n
        radius = 0.75 * math.sqrt(area_per_tongue)  # tongues overlap to cover the footprint
        if cells.shape[0] <= n_pool and n == 1:
            radius = 0.5 * truth.diameter_m
        xy = cells[pick] + (self._tongue_offset[:n] - 0.5) * 0.5 * cell
        z0 = self._elevation_at(xy)
        rate = 1.0 / math.sqrt(max(truth.diameter_m, _MIN_DIAMETER_M))
        self._phase_s += max(time_s - self._phase_at_s, 0.0) * rate
        self._phase_at_s = time_s
        warped = self._phase_s + self._tongue_phase[:n]
        f_h = self._flicker.values(warped, output="height")
        f_b = self._flicker.values(warped, output="brightness")
        h = truth.flame_height_m * f_h
        lean = np.clip(np.asarray(wind_m_s[:2]) / 6.0, -0.8, 0.8)  # flames lean with the wind
        self._layout = (xy.copy(), np.asarray(z0, dtype=np.float64).copy(), radius, lean.copy())
        ids = slice(0, n)
        for kind, h_frac, z_frac, r_frac, rgba in (
            ("core", 0.45, 0.22, 0.75, _CORE_RGBA),
            ("flame", 1.0, 0.5, 1.0, _BODY_RGBA),
            ("tip", 0.35, 0.88, 0.5, _TIP_RGBA),
        ):
            gid = g[kind][ids]
            model.geom_size[gid, 0] = radius * r_frac
            model.geom_size[gid, 1] = radius * r_frac
            model.geom_size[gid, 2] = 0.5 * h * h_frac
            model.geom_pos[gid, 0] = xy[:, 0] + lean[0] * h * z_frac
            model.geom_pos[gid, 1] = xy[:, 1] + lean[1] * h * z_frac
            model.geom_pos[gid, 2] = z0 + h * z_frac
            gain = 1.0 if kind == "core" else 1.0 / _LIT_GAIN
            model.geom_rgba[gid, :3] = np.clip(np.outer(f_b, rgba) * gain, 0.0, 1.0)
            model.geom_rgba[gid, 3] = 1.0  # opaque: translucent geoms write no depth
            _set_bounds(model, gid)
        emb = g["ember"][ids]
        model.geom_size[emb, 0] = 1.25 * radius
        model.geom_size[emb, 1] = 0.03
        model.geom_pos[emb, 0], model.geom_pos[emb, 1] = xy[:, 0], xy[:, 1]
        model.geom_pos[emb, 2] = z0 + 0.02
        model.geom_rgba[emb, :3] = _EMBER_RGBA
        model.geom_rgba[emb, 3] = 1.0
        _set_bounds(model, emb)
        self._update_smoke(model, time_s, wind_m_s, truth)

    def _update_smoke(self, model, time_s, wind_m_s, truth: FireTruth) -> None:
        ids = self._geoms["smoke"]
        if ids.size == 0:
            return
        age = ((time_s / _SMOKE_LIFETIME_S) + self._smoke_phase) % 1.0 * _SMOKE_LIFETIME_S
        base = truth.centre_m + np.array([0.0, 0.0, truth.flame_height_m])
        drift = np.asarray([wind_m_s[0], wind_m_s[1], _PLUME_RISE_M_S])
        pos = base[None, :] + age[:, None] * drift[None, :]
        radius = 0.4 * max(truth.diameter_m, 0.5) + 0.35 * age  # the plume widens as it rises
        model.geom_pos[ids] = pos
        model.geom_size[ids] = np.stack([radius, radius, 0.7 * radius], axis=1)
        model.geom_rgba[ids, 3] = _SMOKE_ALPHA * (1.0 - age / _SMOKE_LIFETIME_S)
        _set_bounds(model, ids)


def _set_bounds(model: mujoco.MjModel, ids: np.ndarray) -> None:
    """Refresh the bounding sphere and box MuJoCo's ray casts cull with after a resize."""
    size = model.geom_size[ids]
    cyl = model.geom_type[ids] == mujoco.mjtGeom.mjGEOM_CYLINDER
    half = np.where(cyl[:, None], size[:, [0, 0, 1]], size)  # cylinder: radius, half-height
    model.geom_aabb[ids, :3] = 0.0
    model.geom_aabb[ids, 3:] = half
    model.geom_rbound[ids] = np.where(cyl, np.hypot(size[:, 0], size[:, 1]), size.max(axis=1))
