"""The visual camera's radiance pass: one HDR image in physical units, from the world's renders.

MuJoCo renders geometry; this module computes light. Per camera frame:

1. **One pass.** One MuJoCo render gives each pixel's geom id and depth. Flames, embers and
   smoke are left out of it: the flame is a volume here (:mod:`scenes.flame_field`), so each
   pixel names the surface behind it.
2. **Surfaces.** Back-projected through the true camera pose, each pixel has a world point, a
   normal (the DEM's on terrain, the depth's screen-space normal elsewhere) and a linear
   albedo: on the ground, the ground texture's (built as ``sRGB(albedo * TEXTURE_EXPOSURE)``
   by :mod:`scenes.landcover`) sampled at the world point from its pyramid at the level of
   the pixel's footprint; elsewhere its material's measured reflectance
   (:data:`MEASURED_ALBEDO`).
   Radiance, in the raw unit of :mod:`scenes.spectral` (a white Lambertian facing the sun
   reads 1)::

       L = rho (cos_s V + S (1 + n_z) / 2 + rho_g (sin h + S) (1 - n_z) / 2)

   with ``cos_s = max(n . s, 0)``, ``V`` the sun's visibility (baked once: DEM self-shadow and
   the shadows of trees, buildings and objects, crowns passing :data:`CANOPY_TRANSMITTANCE`),
   ``S`` the sky's reading on a level white (:meth:`scenes.sky.SkyModel.irradiance_raw`),
   ``(1 + n_z) / 2`` the isotropic sky-view factor of a tilted plane and ``(1 - n_z) / 2``
   its view of the ground (Liu and Jordan, Solar Energy 4, 1960), ``rho_g`` the ground's mean
   albedo. Burning ground glows and burnt ground is char (:data:`CHAR_ALBEDO`).
3. **Sky** pixels take the sky model's radiance in their direction (a table over azimuth and
   elevation, interpolated).
4. **Air.** Koschmieder's law: a surface at distance ``d`` is seen as
   ``L tau + L_h (1 - tau)``, ``tau = exp(-3.912 d / V_m)`` with the visibility ``V_m`` (the
   range at which a black object keeps 2 % contrast) and ``L_h`` the horizon sky's radiance in
   the ray's azimuth (the airlight).
5. **Flames** are ray-marched through each fire's turbulent volume up to the surface behind,
   composited over it (their emission attenuated by the air over the fire's distance).

**Ground truth** (:class:`RadianceFrame`): a pixel shows fire where a flame's *visible*
opacity reaches 1/2: its optical opacity times the transmittance of the smoke on the ray
(decisions: the burning ground under the flames is char with an ember glow a daylight camera
cannot see, ~1 % of the ground's radiance at 1100 K, and real annotations mark the flames
one can see, so that is what the truth marks; visible light does not cross dense smoke,
which hides the flames from the downwind side). The smoke's transmittance is taken over the
whole ray: for the downward views of the bench the plume, which rises from the flames' tops,
lies in front of the flames it covers, not behind them.

Stated simplifications: no shadows cast on objects by other objects (their own shading is
``n . s``); the isotropic sky; the ground-reflected term uses one mean albedo; Lambertian
surfaces except water, which also mirrors the sky (Fresnel) and glints in the sun (Cox and
Munk's wind-roughened slopes).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import mujoco
import numpy as np

from scenes.cameras import world_rays
from scenes.flame_field import FlameOptics, FlameTongue, FlameVolume, spectral_soot_absorption
from scenes.landcover import TEXTURE_EXPOSURE, LandCoverClass
from scenes.sky import SkyModel
from scenes.smoke import SmokeOptics, SmokePlume
from scenes.spectral import BlackbodyColourTable, SpectralResponse, effective_wavelengths_nm

__all__ = [
    "CANOPY_TRANSMITTANCE",
    "CHAR_ALBEDO",
    "MEASURED_ALBEDO",
    "AtmosphereConfig",
    "RadianceFrame",
    "RadianceRenderer",
]

#: Visible reflectance (linear, at about 650 / 550 / 450 nm) of the materials the world's
#: meshes use (:data:`scenes.meshes.MATERIAL_KEYS`), read off published spectra and rounded:
#: forest canopy (leaves with their own shading: Jensen, "Remote Sensing of the Environment",
#: 2007, Landsat TM bands 3 / 2 / 1 over conifer and broadleaf stands); dry grass and
#: senescent and autumn leaves, bark (ECOSTRESS spectral library, Meerdink et al., Remote
#: Sens. Environ. 230, 2019); painted walls, shingle, clay tile and metal roofs (LBNL Cool
#: Roof Rating Council data); aged asphalt (Pomerantz et al., LBNL-43442, 2003: 0.10-0.18);
#: car paints, glass and tyre rubber (ECOSTRESS manmade materials).
MEASURED_ALBEDO: dict[str, tuple[float, float, float]] = {
    "bark": (0.12, 0.10, 0.08),
    "foliage": (0.04, 0.08, 0.03),
    "foliage_dry": (0.30, 0.25, 0.13),
    "foliage_autumn": (0.35, 0.15, 0.04),
    "wall": (0.65, 0.63, 0.58),
    "roof": (0.10, 0.10, 0.10),
    "roof_red": (0.40, 0.16, 0.10),
    "roof_metal": (0.55, 0.56, 0.58),
    "asphalt": (0.10, 0.10, 0.10),
    "car_body": (0.05, 0.08, 0.20),
    "car_body_orange": (0.70, 0.25, 0.03),
    "glass": (0.05, 0.06, 0.07),
    "tyre": (0.03, 0.03, 0.03),
}
#: Share of the sun a tree crown's shadow lets through: Beer-Lambert through the crown,
#: ``exp(-G Omega LAI)`` with leaf area index 3, projection function ``G = 0.5`` (spherical
#: leaf angles) and clumping ``Omega = 0.8`` (Chen and Black, Plant Cell Environ. 15, 1992).
CANOPY_TRANSMITTANCE = math.exp(-0.5 * 0.8 * 3.0)
#: Visible reflectance of freshly burnt ground (char and black ash: 0.04-0.06; Smith et al.,
#: Int. J. Wildland Fire 19, 2010).
CHAR_ALBEDO = 0.05
_GROUND_ALBEDO = 0.11  # the scene-average albedo of the land cover (scenes.landcover)
_EMBER_TEMPERATURE_K = 1100.0  # glowing char, 750-950 degC in moving air (Urban et al. 2019)
_EMBER_COVER = 0.5  # share of a burning cell's ground glowing (the rest ash)
_EMBER_EMISSIVITY = 0.9
_KOSCHMIEDER = 3.912  # -ln(0.02): the 2 % contrast threshold that defines the visibility
_SKY_TABLE_STEP_DEG = 0.5
_SHADOW_RES_MIN_M = 0.25
_SHADOW_MAX_PX = 2048
_FLAME_OPACITY_TRUTH = 0.5
_SMOKE_GRID_PX = 160  # the numpy path traces the smoke on a grid this many columns across
_FLAME_SAMPLES = 32  # ray-march steps through a fire's flame box
_SMOKE_SAMPLES = 32  # and through its plume's box
#: Below this scale the ground's texture is replaced by scale-invariant detail
#: (:meth:`RadianceRenderer._ground_detail`), which continues down to
#: :data:`DETAIL_FINEST_M` (a grass blade is 3-10 mm wide; the closest bundled views resolve
#: about 2.5 cm).
DETAIL_BASE_M = 1.0
DETAIL_FINEST_M = 0.01
_NO_DETAIL = (LandCoverClass.WATER, LandCoverClass.ROAD)  # smooth; drawn lines and edges
_DETAIL_MAX_OCTAVES = 8
_OCCLUDERS = ("vegetation", "building", "road_vehicle", "distractor", "other")
_SRGB_DECODE = np.where(
    np.arange(256) / 255.0 <= 0.04045,
    np.arange(256) / 255.0 / 12.92,
    ((np.arange(256) / 255.0 + 0.055) / 1.055) ** 2.4,
).astype(np.float32)


@dataclass(frozen=True)
class AtmosphereConfig:
    """The air the visual camera looks through.

    Attributes:
        turbidity: Preetham's turbidity (2: very clear, 3: clear, 6: hazy), [1.7, 10].
        visibility_m: meteorological visibility, metres (> 0): the distance at which a black
            object keeps 2 % contrast against the horizon (20 km: a clear day).
    """

    turbidity: float = 3.0
    visibility_m: float = 20_000.0

    def __post_init__(self) -> None:
        if not 1.7 <= float(self.turbidity) <= 10.0:
            raise ValueError(f"atmosphere.turbidity: must be in [1.7, 10], got {self.turbidity!r}")
        v = float(self.visibility_m)
        if not (math.isfinite(v) and v > 0.0):
            raise ValueError(f"atmosphere.visibility_m: must be > 0, got {self.visibility_m!r}")


@dataclass(frozen=True, eq=False)
class RadianceFrame:
    """One radiance image and what it shows.

    Attributes:
        radiance: (H, W, 3) float32 raw camera RGB (:mod:`scenes.spectral`'s unit), >= 0.
        depth_m: (H, W) float32 depth along the optical axis (inf: sky).
        geom_id: (H, W) int32 geom behind each pixel (flames and smoke left out; -1: sky).
        flame_opacity: (H, W) float32 the flames' visible opacity along each ray: their mean
            optical opacity times the transmittance of the smoke on the ray.
        fire_truth: (H, W) bool: a flame at least half visible (module docstring).
    """

    radiance: np.ndarray
    depth_m: np.ndarray
    geom_id: np.ndarray
    flame_opacity: np.ndarray
    fire_truth: np.ndarray


def _material_key(name: str) -> str | None:
    for key in sorted(MEASURED_ALBEDO, key=len, reverse=True):
        if name.endswith(key):
            return key
    return None


class RadianceRenderer:
    """Computes a world's visual radiance images for one camera response (module docstring).

    Built once per world (it bakes the sun's shadows and the sky), then :meth:`render` per
    frame. Randomness (the flames' turbulence) comes from ``rng``, one child stream per fire.

    Args:
        world: a built :class:`scenes.world.World`.
        response: the camera's spectral response.
        atmosphere: the air.
        rng: seeds the flame volumes.
        method: ``"gl"`` (the fragment shader of :mod:`scenes.radiance_gl`, the fast path) or
            ``"numpy"`` (this module's reference implementation).
    """

    def __init__(
        self,
        world,
        response: SpectralResponse,
        atmosphere: AtmosphereConfig | None = None,
        *,
        rng: np.random.Generator,
        method: str = "gl",
    ) -> None:
        if method not in ("gl", "numpy"):
            raise ValueError(f"radiance.method: must be 'gl' or 'numpy', got {method!r}")
        self.method = method
        self._shader = None
        self.world = world
        self.response = response
        self.atmosphere = atmosphere or AtmosphereConfig()
        sun = world.config.sun
        self._sun = np.asarray(sun.direction, dtype=np.float64)
        self.sky = SkyModel(self._sun, response, self.atmosphere.turbidity)
        self._sky_level = self.sky.irradiance_raw().astype(np.float32)
        self._sky_table = self._tabulate_sky()
        self._inv_colour = np.linalg.inv(response.colour_matrix).T.astype(np.float32)
        self._albedo_lut = self._geom_albedo()
        self._category = np.asarray(world.geom_category)
        self._terrain_code = world_categories(world).index("terrain")
        self._normals = self._terrain_normals()
        self._shadow, self._shadow_geo = self._bake_sun_visibility()
        self._ground, self._ground_geo, self._ground_texel_m = self._ground_pyramid()
        top = len(self._ground) - 2
        self._detail_base = int(
            min(max(math.ceil(math.log2(DETAIL_BASE_M / self._ground_texel_m)), 0), top)
        )
        base_m = self._ground_texel_m * 2.0**self._detail_base
        self._detail_sigma = self._detail_amplitudes()
        self._detail_octaves = int(
            min(max(math.ceil(math.log2(base_m / DETAIL_FINEST_M)), 0), _DETAIL_MAX_OCTAVES)
        )
        table = BlackbodyColourTable(response)
        lam = effective_wavelengths_nm(response, 1400.0)
        self._table = table
        self._lambda = lam
        self._flames = {}
        self._smoke = {}
        for f, child in zip(world.fires, rng.spawn(len(world.fires)), strict=True):
            flame_rng, smoke_rng = child.spawn(2)
            self._flames[f.config.fire_id] = FlameVolume(flame_rng, table, lam)
            if f.config.smoke_puffs > 0:
                self._smoke[f.config.fire_id] = SmokePlume(smoke_rng, self._sun, self._sky_level)
        self._ember = (
            table.raw(_EMBER_TEMPERATURE_K) * np.float32(_EMBER_COVER * _EMBER_EMISSIVITY)
        ).astype(np.float32)
        self._hidden = np.concatenate(
            [np.zeros(0, np.intp)]
            + [f.geom_ids() for f in world.fires]
            + [h.body_geom_ids() for h in world.vehicles.values()]
        ).astype(np.intp)

    # ------------------------------------------------------------------ baked once
    def _tabulate_sky(self) -> np.ndarray:
        step = _SKY_TABLE_STEP_DEG
        el = np.radians(np.arange(0.0, 90.0 + step / 2, step))
        az = np.radians(np.arange(0.0, 360.0 + step / 2, step))
        ee, aa = np.meshgrid(el, az, indexing="ij")
        d = np.stack([np.sin(aa) * np.cos(ee), np.cos(aa) * np.cos(ee), np.sin(ee)], axis=-1)
        return self.sky.raw(d).astype(np.float32)  # (n_el, n_az, 3), azimuth from north

    def _sky_lookup(self, dirs: np.ndarray, horizon: bool = False) -> np.ndarray:
        """(N, 3) sky radiance in (N, 3) directions (or at the horizon of their azimuths)."""
        step = _SKY_TABLE_STEP_DEG
        az = np.degrees(np.arctan2(dirs[:, 0], dirs[:, 1])) % 360.0
        el = np.zeros_like(az) if horizon else np.degrees(np.arcsin(np.clip(dirs[:, 2], 0, 1)))
        return _sample(self._sky_table, az / step, el / step)

    def _geom_albedo(self) -> np.ndarray:
        """(ngeom, 3) float32 linear albedo per geom: measured by material key, else its colour."""
        m = self.world.model
        out = np.zeros((m.ngeom, 3), np.float32)
        for g in range(m.ngeom):
            mat = int(m.geom_matid[g])
            key = None
            if mat >= 0:
                key = _material_key(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_MATERIAL, mat) or "")
            if key is not None:
                out[g] = MEASURED_ALBEDO[key]
            elif mat >= 0:
                out[g] = m.mat_rgba[mat, :3] * m.geom_rgba[g, :3]
            else:
                out[g] = m.geom_rgba[g, :3]
        return out

    def _ground_pyramid(self) -> tuple[list[np.ndarray], tuple[float, ...], float]:
        """The ground texture as linear albedo, with its area-averaged pyramid.

        Returns the levels (level 0: the texture, each next one half as large, as GL's mipmap
        sizes), the span ``(x_min, y_max, width_m, height_m)`` (row 0 north, as MuJoCo maps it
        onto the heightfield: :func:`scenes.landcover.heightfield_extent_m`) and level 0's
        texel size, metres.
        """
        from scenes.landcover import heightfield_extent_m

        m = self.world.model
        t = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TEXTURE, "ground")
        if t < 0:
            raise ValueError("radiance: the world has no 'ground' texture")
        h, w, c = int(m.tex_height[t]), int(m.tex_width[t]), int(m.tex_nchannel[t])
        adr = int(m.tex_adr[t])
        codes = np.asarray(m.tex_data[adr : adr + h * w * c]).reshape(h, w, c)[..., :3]
        level = _SRGB_DECODE[codes] / np.float32(TEXTURE_EXPOSURE)
        levels = [np.ascontiguousarray(level, dtype=np.float32)]
        while max(levels[-1].shape[:2]) > 1:
            lh, lw = levels[-1].shape[:2]
            size = (max(1, lw // 2), max(1, lh // 2))
            levels.append(cv2.resize(levels[-1], size, interpolation=cv2.INTER_AREA))
        x_min, x_max, y_min, y_max = heightfield_extent_m(self.world.terrain)
        texel = 0.5 * ((x_max - x_min) / w + (y_max - y_min) / h)
        return levels, (x_min, y_max, x_max - x_min, y_max - y_min), texel

    def _detail_amplitudes(self) -> np.ndarray:
        """(n_classes,) float32 std of log luma in one octave of the texture, per class.

        The octave just above the detail's base level (that level less the next one brought
        back up), over the texels of each class at least two cover cells from another class;
        0 for water and roads and for a class the texture does not show.
        """
        from scenes.landcover import heightfield_extent_m, texture_class_map

        b = self._detail_base
        l0, l1 = self._ground[b], self._ground[b + 1]
        h, w = l0.shape[:2]
        luma = np.log(np.maximum(l0 @ np.float32([0.2126, 0.7152, 0.0722]), 1e-4))
        up = cv2.resize(
            np.log(np.maximum(l1 @ np.float32([0.2126, 0.7152, 0.0722]), 1e-4)),
            (w, h),
            interpolation=cv2.INTER_LINEAR,
        )
        band = luma - up
        cover = self.world.land_cover
        classes = texture_class_map(
            cover, (h, w), extent_m=heightfield_extent_m(self.world.terrain)
        )
        texel = self._ground_texel_m * 2.0**b
        margin = max(1, round(2.0 * cover.resolution_m / texel))
        kernel = np.ones((2 * margin + 1, 2 * margin + 1), np.uint8)
        out = np.zeros(len(LandCoverClass), np.float32)
        for c in LandCoverClass:
            if c in _NO_DETAIL:
                continue
            inner = cv2.erode((classes == c).astype(np.uint8), kernel).astype(bool)
            if inner.sum() >= 100:
                out[int(c)] = float(np.std(band[inner]))
        return out

    def _ground_detail(self, p, foot, classes) -> np.ndarray:
        """(N,) float32 luminance factor of the ground's sub-texel detail (mean about 1).

        Octave ``k`` (``k = 1..K``) has lattice spacing ``l_k = T / 2^k``, ``T`` the texel of
        the base level (the first at least :data:`DETAIL_BASE_M`), and the class's std in the
        texture's octave above ``T`` (:meth:`_detail_amplitudes`): equal variance per octave is
        the ``P(f) ~ f^-2`` spectrum of natural scenes (Field, JOSA A 4, 1987; van der Schaaf
        and van Hateren, Vision Res. 36, 1996; Ruderman, Network 5, 1994, in woodland),
        continued below the base level. The texture's own fine levels are band-limited (its
        noise stops at 0.4 m and is magnified bilinearly below its texel), so they are not
        used on detailed classes. An
        octave fades out as its spacing falls from two pixel footprints to one: its power lies
        below one cycle per two spacings, so the sampling resolves it down to there (clamping:
        Norton, Rockwood and Skolmoski, SIGGRAPH 1982). Log-normal, ``exp(g - var(g) / 2)``,
        so the factor stays positive and its mean is about 1.
        """
        sigma = self._detail_sigma[classes]
        g = np.zeros(p.shape[0], np.float64)
        var = np.zeros(p.shape[0], np.float64)
        for k in range(1, self._detail_octaves + 1):
            spacing = self._ground_texel_m * 2.0**self._detail_base / 2.0**k
            wgt = np.clip(np.log2(spacing / foot), 0.0, 1.0)
            if not wgt.any():
                break
            n = value_noise(p[:, 0] / spacing, p[:, 1] / spacing, k)
            g += wgt * sigma * n
            var += (wgt * sigma) ** 2
        return np.exp(g - 0.5 * var).astype(np.float32)

    def _ground_albedo(self, p, dist, normals, dirs, fx_px: float) -> np.ndarray:
        """(N, 3) ground albedo at world points seen at ``dist`` along ``dirs``.

        The pyramid level matches the pixel's footprint on the ground: ``d / f`` across the
        ray and ``d / (f cos i)`` along it, their geometric mean (GL's isotropic level would
        take the larger and blur slanted views); adjacent levels blended linearly; then the
        sub-texel detail (:meth:`_ground_detail`).
        """
        x0, y1, w_m, h_m = self._ground_geo
        cos_i = np.maximum(np.abs(np.einsum("nc,nc->n", normals, dirs)), 0.05)
        foot = dist / (fx_px * np.sqrt(cos_i))
        top = len(self._ground) - 1
        lod = np.clip(np.log2(foot / self._ground_texel_m), 0.0, top).astype(np.float32)
        classes = self.world.land_cover.class_at(p[:, :2]).astype(np.intp)
        detailed = self._detail_sigma[classes] > 0.0
        if self._detail_octaves:
            lod[detailed] = np.maximum(lod[detailed], np.float32(self._detail_base))
        u = ((p[:, 0] - x0) / w_m).astype(np.float32)
        v = ((y1 - p[:, 1]) / h_m).astype(np.float32)
        lo = np.floor(lod).astype(np.intp)
        out = np.zeros((p.shape[0], 3), np.float32)
        for k in np.unique(lo):
            sel = lo == k
            a = self._level_sample(int(k), u[sel], v[sel])
            b = self._level_sample(min(int(k) + 1, top), u[sel], v[sel])
            frac = (lod[sel] - k)[:, None]
            out[sel] = a + (b - a) * frac
        if self._detail_octaves:
            out *= self._ground_detail(p, foot, classes)[:, None]
        return out

    def _level_sample(self, k: int, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        level = self._ground[k]
        lh, lw = level.shape[:2]
        return _sample(level, u * lw - 0.5, v * lh - 0.5)

    def _terrain_normals(self) -> np.ndarray:
        ter = self.world.terrain
        gy, gx = np.gradient(ter.elevation_m, ter.resolution_m)
        n = np.stack([-gx, -gy, np.ones_like(gx)], axis=-1)
        return (n / np.linalg.norm(n, axis=-1, keepdims=True)).astype(np.float32)

    def _bake_sun_visibility(self):
        """Sun visibility on the ground: DEM self-shadow times the objects' shadows."""
        ter = self.world.terrain
        s = self._sun
        ny, nx = ter.shape
        res = ter.resolution_m
        x0, y0 = ter.origin_m
        # DEM self-shadow: march towards the sun; a sample is lit unless terrain rises above
        # the sun ray within the DEM.
        cx = x0 + (np.arange(nx) + 0.5) * res
        cy = y0 + (np.arange(ny) + 0.5) * res
        gx, gy = np.meshgrid(cx, cy)
        z = ter.elevation_m
        lit = np.ones((ny, nx), bool)
        horiz = math.hypot(s[0], s[1])
        if horiz > 1e-9:
            step = 0.5 * res
            rise = s[2] / horiz  # metres up per metre along the ground
            relief = float(z.max() - z.min())
            n_steps = int(min(relief / max(rise, 1e-6), math.hypot(*ter.extent_m[2:4])) / step) + 1
            ux, uy = s[0] / horiz, s[1] / horiz
            for k in range(1, n_steps + 1):
                d = k * step
                xy = np.stack([gx + ux * d, gy + uy * d], axis=-1)
                inside = (
                    (xy[..., 0] >= x0)
                    & (xy[..., 0] <= x0 + nx * res)
                    & (xy[..., 1] >= y0)
                    & (xy[..., 1] <= y0 + ny * res)
                )
                if not inside.any():
                    break
                above = ter.elevation_at(xy) > z + rise * d + 0.05
                lit &= ~(above & inside)
        # Objects: each occluder's vertices projected along the sun onto the level of its
        # base, the convex hull filled with its transmittance.
        extent = max(nx, ny) * res
        sres = max(_SHADOW_RES_MIN_M, extent / _SHADOW_MAX_PX)
        sx = math.ceil(nx * res / sres)
        sy = math.ceil(ny * res / sres)
        shade = np.ones((sy, sx), np.float32)
        m, data = self.world.model, self.world.data
        cats = world_categories(self.world)
        codes = {cats.index(c) for c in _OCCLUDERS if c in cats}
        veg = cats.index("vegetation") if "vegetation" in cats else -1
        for g in range(m.ngeom):
            c = int(self.world.geom_category[g])
            if c not in codes or m.geom_rgba[g, 3] == 0.0:
                continue
            pts = _geom_points(m, data, g)
            base = float(ter.elevation_at(data.geom_xpos[g][None, :2])[0])
            drop = np.maximum(pts[:, 2] - base, 0.0) / max(s[2], 1e-6)
            gxy = pts[:, :2] - drop[:, None] * s[None, :2]
            px = np.round(
                np.stack([(gxy[:, 0] - x0) / sres, (gxy[:, 1] - y0) / sres], axis=1) * 16.0
            ).astype(np.int32)
            hull = cv2.convexHull(px)
            value = CANOPY_TRANSMITTANCE if c == veg else 0.0
            layer = np.ones_like(shade)
            cv2.fillConvexPoly(layer, hull, float(value), lineType=cv2.LINE_8, shift=4)
            np.minimum(shade, layer, out=shade)
        return lit.astype(np.float32), (x0, y0, sres, shade)

    # ------------------------------------------------------------------ per frame
    def _ground_lookup(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N, 3) DEM normals and (N,) sun visibility at ground points."""
        ter = self.world.terrain
        res = ter.resolution_m
        x0, y0 = ter.origin_m
        fx = (xy[:, 0] - x0) / res - 0.5
        fy = (xy[:, 1] - y0) / res - 0.5
        n = _sample(self._normals, fx, fy)
        lit = _sample(self._shadow, fx, fy)
        sx0, sy0, sres, shade = self._shadow_geo
        obj = _sample(shade, (xy[:, 0] - sx0) / sres - 0.5, (xy[:, 1] - sy0) / sres - 0.5)
        return n / np.linalg.norm(n, axis=1, keepdims=True), lit * obj

    def render(
        self, renderer, vehicle: str, camera: str, *, method: str | None = None
    ) -> RadianceFrame:
        """The radiance image of ``vehicle``'s ``camera`` now (module docstring).

        Args:
            renderer: a :class:`scenes.render.SceneRenderer` of the camera's size.
            vehicle: the vehicle.
            camera: its camera (``"visual"``).
            method: ``"gl"`` or ``"numpy"``; None: the renderer's own.
        """
        world = self.world
        k = world.camera_intrinsics(vehicle, camera)
        cam = world.camera_id(vehicle, camera)
        # one MuJoCo pass: geom ids and depth (the ground's albedo is sampled at each
        # pixel's world point, every other surface's is its geom's)
        frame = renderer.render(
            world.data, cam, rgb=False, depth=True, segmentation=True, hidden_geoms=self._hidden
        )
        pose = world.sensor_pose_true(vehicle, camera)
        how = method or self.method
        if how == "gl":
            radiance, opacity = self._shade_gl(frame, pose, k)
        elif how == "numpy":
            radiance, opacity = self._shade_numpy(frame, pose, k)
        else:
            raise ValueError(f"render.method: must be 'gl' or 'numpy', got {how!r}")
        return RadianceFrame(
            radiance=radiance,
            depth_m=frame.depth_m,
            geom_id=frame.geom_id,
            flame_opacity=opacity,
            fire_truth=opacity >= _FLAME_OPACITY_TRUTH,
        )

    def _shade_numpy(self, frame, pose, k) -> tuple[np.ndarray, np.ndarray]:
        """The reference: (H, W, 3) radiance and (H, W) flame opacity, in numpy."""
        world = self.world
        rot, pos = pose.rotation, pose.position_m
        dirs = world_rays(k, rot)  # (H, W, 3)
        depth = frame.depth_m
        gid = frame.geom_id
        h, w = depth.shape
        ray_len = depth / np.maximum(
            np.einsum("hwc,c->hw", dirs, rot[:, 2].astype(np.float32)), 1e-6
        )
        sky = ~np.isfinite(depth) | (gid < 0)
        out = np.empty((h, w, 3), np.float32)
        out[sky] = self._sky_lookup(dirs[sky])
        surf = ~sky
        idx = np.flatnonzero(surf.ravel())
        d_s = dirs.reshape(-1, 3)[idx]
        dist = ray_len.reshape(-1)[idx]
        p = pos[None, :] + d_s.astype(np.float64) * dist[:, None]
        g = gid.reshape(-1)[idx]
        cat = self._category[g]
        terrain = cat == self._terrain_code
        # albedo: the ground texture at the world point, or the geom's measured albedo
        albedo = self._albedo_lut[g].copy()
        normals = _screen_normals(back=pos, points=p.reshape(-1, 3), idx=idx, shape=(h, w))
        vis = np.ones(idx.size, np.float32)
        if terrain.any():
            n_t, vis_t = self._ground_lookup(p[terrain, :2])
            normals[terrain] = n_t
            vis[terrain] = vis_t
            albedo[terrain] = self._ground_albedo(
                p[terrain], dist[terrain], n_t, d_s[terrain], k.fx_px
            )
        # fire on the ground: char under the flames and behind the front, embers glowing
        emit = np.zeros((idx.size, 3), np.float32)
        if terrain.any():
            b, burnt = self._burn_state(p[terrain, :2])
            t_idx = np.flatnonzero(terrain)
            char = b | burnt
            albedo[t_idx[char]] = CHAR_ALBEDO
            emit[t_idx[b]] = self._ember
        s = self._sun.astype(np.float32)
        cos_s = np.maximum(normals @ s, 0.0) * vis
        nz = normals[:, 2]
        sky_l = self._sky_level[None, :]
        light = (
            cos_s[:, None]
            + sky_l * (0.5 * (1.0 + nz))[:, None]
            + np.float32(_GROUND_ALBEDO) * (s[2] + sky_l) * (0.5 * (1.0 - nz))[:, None]
        )
        rad = (albedo @ self._inv_colour).clip(0.0, None) * light + emit
        if terrain.any():
            t_idx = np.flatnonzero(terrain)
            water = world.land_cover.class_at(p[terrain, :2]) == LandCoverClass.WATER
            if water.any():
                w_idx = t_idx[water]
                rad[w_idx] += self._water_reflection(d_s[w_idx], vis[w_idx])
        tau = np.exp(-_KOSCHMIEDER * dist / self.atmosphere.visibility_m).astype(np.float32)
        air = self._sky_lookup(d_s, horizon=True)
        rad = rad * tau[:, None] + air * (1.0 - tau[:, None])
        out.reshape(-1, 3)[idx] = rad
        # flames, at full resolution over their boxes' footprints in the image
        opacity = np.zeros((h, w), np.float32)
        max_range = np.where(np.isfinite(ray_len), ray_len, np.inf).astype(np.float64)
        for fire in world.fires:
            tongues, optics = fire_tongues(fire, world.time_s)
            if not tongues:
                continue
            vol = self._flames[fire.config.fire_id]
            rect = _screen_rect(*vol.bounds(tongues), rot, pos, k)
            if rect is None:
                continue
            r0, r1, c0, c1 = rect
            d_rect = dirs[r0:r1, c0:c1].reshape(-1, 3).astype(np.float64)
            em, tr = vol.trace(
                pos, d_rect, max_range[r0:r1, c0:c1].reshape(-1), tongues, optics, world.time_s
            )
            d_fire = float(np.linalg.norm(tongues[0].base_m - pos))
            t_air = np.float32(math.exp(-_KOSCHMIEDER * d_fire / self.atmosphere.visibility_m))
            shape = (r1 - r0, c1 - c0, 3)
            view = out[r0:r1, c0:c1]
            view[:] = view * tr.reshape(shape) + em.reshape(shape) * t_air
            op = opacity[r0:r1, c0:c1]
            np.maximum(op, 1.0 - tr.mean(axis=1).reshape(shape[:2]), out=op)
        # smoke, on a coarser grid over its box's footprint (it is smooth), upsampled
        for fire in world.fires:
            src = self._smoke_source(fire)
            if src is None:
                continue
            plume = self._smoke[fire.config.fire_id]
            rect = _screen_rect(*plume.box(src), rot, pos, k)
            if rect is None:
                continue
            r0, r1, c0, c1 = rect
            step = max(1, w // _SMOKE_GRID_PX)
            rows = np.arange(r0, r1, step)
            cols = np.arange(c0, c1, step)
            centre_r = np.minimum(rows + step // 2, r1 - 1)
            centre_c = np.minimum(cols + step // 2, c1 - 1)
            d_grid = dirs[np.ix_(centre_r, centre_c)].reshape(-1, 3).astype(np.float64)
            rng_grid = max_range[np.ix_(centre_r, centre_c)].reshape(-1)
            em, tr = plume.trace(pos, d_grid, rng_grid, src, world.time_s)
            gshape = (rows.size, cols.size)
            size = (c1 - c0, r1 - r0)
            em_full = cv2.resize(em.reshape(*gshape, 3), size, interpolation=cv2.INTER_LINEAR)
            tr_full = cv2.resize(tr.reshape(gshape), size, interpolation=cv2.INTER_LINEAR)
            view = out[r0:r1, c0:c1]
            view[:] = view * tr_full[..., None] + em_full.reshape(view.shape)
            opacity[r0:r1, c0:c1] *= tr_full  # what the smoke in front lets through
        return np.maximum(out, 0.0), opacity

    def _smoke_source(self, fire) -> SmokeOptics | None:
        """The fire's plume source now, or None (no smoke, or not burning)."""
        truth_f = fire.truth(self.world.time_s)
        if fire.config.fire_id not in self._smoke or not truth_f.burning:
            return None
        _, optics = fire_tongues(fire, self.world.time_s)
        return SmokeOptics(
            base_m=truth_f.centre_m,
            base_radius_m=0.5 * truth_f.diameter_m,
            flame_height_m=truth_f.flame_height_m,
            heat_release_kw=truth_f.heat_release_kw,
            wind_m_s=np.asarray(self.world.config.wind_m_s, dtype=np.float64),
            fire_intensity=self._flame_intensity(optics, truth_f),
        )

    def _shade_gl(self, frame, pose, k) -> tuple[np.ndarray, np.ndarray]:
        """The fast path: the same pass as a fragment shader (:mod:`scenes.radiance_gl`)."""
        from scenes.radiance_gl import MAX_FIRES, MAX_TONGUES, GLRadianceShader

        world = self.world
        if len(world.fires) > MAX_FIRES:
            raise ValueError(
                f"radiance: the shader takes at most {MAX_FIRES} fires, the world has "
                f"{len(world.fires)} (use method='numpy')"
            )
        h, w = frame.depth_m.shape
        sh = self._shader
        if sh is None or (sh.width, sh.height) != (w, h):
            if sh is not None:
                sh.close()
            sh = self._shader = GLRadianceShader(w, h)
        sh.begin()
        sh.use("base")
        # once per world
        m = world.model
        geom = np.zeros((1, m.ngeom, 4), np.float32)
        geom[0, :, :3] = self._albedo_lut
        geom[0, :, 3] = self._category
        sh.texture("geom", "t_geom", geom, static=True)
        ter = np.concatenate([self._normals, self._shadow[..., None]], axis=-1).astype(np.float32)
        sh.texture("terrain", "t_terrain", ter, static=True)
        x0s, y0s, sres, shade = self._shadow_geo
        sh.texture("shade", "t_shade", shade.astype(np.float32), static=True)
        cover = world.land_cover
        sh.texture("cover", "t_cover", np.asarray(cover.classes, np.uint8), static=True)
        sh.texture("sky", "t_sky", self._sky_table, static=True)
        sh.texture("ground", "t_ground", self._ground, "mip", static=True)
        sh.texture("bb", "t_bb", self._table.values.astype(np.float32), "1d", static=True)
        fires = list(world.fires)
        n_f = len(fires)
        t_now = world.time_s
        if "turb" not in sh._static:
            sh.texture("turb", "t_turb", self._stacked_turbulence("flame"), "3d", static=True)
            sh.texture("sturb", "t_smoke_turb", self._stacked_turbulence("smoke"), "3d",
                       static=True)  # fmt: skip
        else:
            sh.texture("turb", "t_turb", None, "3d", static=True)
            sh.texture("sturb", "t_smoke_turb", None, "3d", static=True)
        n_tongues = [0] * MAX_FIRES
        smoke_on = [0] * MAX_FIRES
        tongue = np.zeros((MAX_FIRES * MAX_TONGUES, 4), np.float32)
        flame_a = np.zeros((MAX_FIRES, 4), np.float32)
        flame_b = np.zeros((MAX_FIRES, 4), np.float32)
        flame_kappa = np.zeros((MAX_FIRES, 3), np.float32)
        flame_lo = np.zeros((MAX_FIRES, 3), np.float32)
        flame_hi = np.zeros((MAX_FIRES, 3), np.float32)
        puff_geo = np.zeros((MAX_FIRES, 4), np.float32)
        burn_disk = np.zeros((MAX_FIRES, 4), np.float32)
        smoke_a = np.zeros((MAX_FIRES, 4), np.float32)
        smoke_b = np.zeros((MAX_FIRES, 4), np.float32)
        smoke_fire = np.zeros((MAX_FIRES, 3), np.float32)
        smoke_lo = np.zeros((MAX_FIRES, 3), np.float32)
        smoke_hi = np.zeros((MAX_FIRES, 3), np.float32)
        puff_rows: list[np.ndarray] = []
        flame_rects: dict[int, tuple[int, int, int, int]] = {}
        smoke_rects: dict[int, tuple[int, int, int, int]] = {}
        n_disks = 0
        pos = pose.position_m
        burn, burn_geo = self._burn_raster(t_now)
        for f, fire in enumerate(fires):
            vol = self._flames[fire.config.fire_id]
            plume = self._smoke.get(fire.config.fire_id)
            if not (hasattr(fire.spread, "burning") and hasattr(fire.spread, "origin_m")):
                tr = fire.truth(t_now)
                rad_m = 0.5 * tr.diameter_m
                lo = np.array([tr.centre_m[0] - rad_m, tr.centre_m[1] - rad_m, tr.centre_m[2] - 1])
                hi = np.array([tr.centre_m[0] + rad_m, tr.centre_m[1] + rad_m, tr.centre_m[2] + 1])
                if tr.burning and _screen_rect(lo, hi, pose.rotation, pos, k) is not None:
                    burn_disk[n_disks] = (*tr.centre_m[:2], rad_m, 1.0)  # its ground in view
                    n_disks += 1
            row = np.zeros(2, np.float32)
            tongues, optics = fire_tongues(fire, t_now)
            if tongues:
                if len(tongues) > MAX_TONGUES:
                    raise ValueError(
                        f"radiance: fire {fire.config.fire_id!r} has {len(tongues)} tongues, "
                        f"the shader takes {MAX_TONGUES} (use method='numpy')"
                    )
                n_tongues[f] = len(tongues)
                for j, tg in enumerate(tongues):
                    tongue[f * MAX_TONGUES + j] = (*tg.base_m, tg.radius_m)
                u_c, lam_z, d = vol._scales(optics)
                height = tongues[0].height_m
                flame_a[f] = (height, *tongues[0].lean, optics.base_temperature_k)
                d_fire = float(np.linalg.norm(tongues[0].base_m - pos))
                t_air = math.exp(-_KOSCHMIEDER * d_fire / self.atmosphere.visibility_m)
                flame_b[f] = (u_c, lam_z, d, t_air)
                flame_kappa[f] = optics.absorption_per_m * 600.0 / self._lambda
                flame_lo[f], flame_hi[f] = vol.bounds(tongues)
                rect = _screen_rect(flame_lo[f], flame_hi[f], pose.rotation, pos, k)
                if rect is not None:
                    flame_rects[f] = rect
                # the puffing latent series over every shed time the volume can ask for
                proc = vol._puff(d)
                dt = proc.dt_s
                lo_t = 60.0 + t_now - (1.0 + 3.5 * 0.35) * height / u_c - 1.0
                hi_t = 60.0 + 30.0 + t_now + 1.0
                first = max(math.floor(max(lo_t, 0.0) / dt), 0)
                n = math.ceil(hi_t / dt) - first + 2
                row = proc.values((first + np.arange(n)) * dt, output="latent").astype(np.float32)
                puff_geo[f, :3] = (first * dt, dt, n)
            puff_rows.append(row)
            src = self._smoke_source(fire) if plume is not None else None
            if src is not None:
                smoke_on[f] = 1
                smoke_a[f] = (*src.base_m, src.base_radius_m)
                smoke_b[f] = (src.flame_height_m, src.heat_release_kw, *src.wind_m_s[:2])
                smoke_fire[f] = src.fire_intensity
                smoke_lo[f], smoke_hi[f] = plume.box(src)
                rect = _screen_rect(smoke_lo[f], smoke_hi[f], pose.rotation, pos, k)
                if rect is not None:
                    smoke_rects[f] = rect
        width = max([r.size for r in puff_rows] + [2])
        puff = np.zeros((max(n_f, 1), width), np.float32)
        for f, r in enumerate(puff_rows):
            puff[f, : r.size] = r
        sh.texture("puff", "t_puff", puff)
        sh.texture("burn", "t_burn", burn)
        # per frame
        depth = np.where(np.isfinite(frame.depth_m), frame.depth_m, 1e30).astype(np.float32)
        sh.texture("depth", "t_depth", depth, "nearest")
        sh.texture("gid", "t_gid", frame.geom_id.astype(np.int32))
        ter_geo = (*world.terrain.origin_m, world.terrain.resolution_m, 0.0)
        uniforms = {
            "W": w,
            "H": h,
            "R": np.asarray(pose.rotation, dtype=np.float32),
            "C": np.asarray(pos, dtype=np.float32),
            "K": (k.fx_px, k.fy_px, k.cx_px, k.cy_px),
            "terrain_code": self._terrain_code,
            "ground_geo": self._ground_geo,
            "ground_lod": (self._ground_texel_m, float(len(self._ground) - 1)),
            "detail_sigma": self._detail_sigma,
            "detail_octaves": self._detail_octaves,
            "detail_base": self._detail_base,
            "detail_base_m": self._ground_texel_m * 2.0**self._detail_base,
            "value_noise_std": _VALUE_NOISE_STD,
            "inv_ccm": np.linalg.inv(self.response.colour_matrix).astype(np.float32),
            "ter_geo": ter_geo,
            "shade_geo": (x0s, y0s, sres, 0.0),
            "cover_geo": (*cover.origin_m, cover.resolution_m, 0.0),
            "water_code": int(LandCoverClass.WATER),
            "sky_step": _SKY_TABLE_STEP_DEG,
            "sun": self._sun.astype(np.float32),
            "sky_level": self._sky_level,
            "ground_albedo": _GROUND_ALBEDO,
            "beta": _KOSCHMIEDER / self.atmosphere.visibility_m,
            "char_albedo": CHAR_ALBEDO,
            "ember": self._ember,
            "glint_var": 0.003 + 0.00512 * float(np.hypot(*world.config.wind_m_s)),
            "n_fires": n_f,
            "time_s": float(t_now),
            "turb_shape": None,
            "n_disks": n_disks,
            "tongue": tongue,
            "flame_a": flame_a,
            "flame_b": flame_b,
            "flame_kappa": flame_kappa,
            "flame_lo": flame_lo,
            "flame_hi": flame_hi,
            "puff_geo": puff_geo,
            "bb_geo": (self._table.t_min_k, 1.0),
            "flame_samples": _FLAME_SAMPLES,
            "burn_geo": burn_geo,
            "burn_disk": burn_disk,
            "smoke_a": smoke_a,
            "smoke_b": smoke_b,
            "smoke_fire": smoke_fire,
            "smoke_lo": smoke_lo,
            "smoke_hi": smoke_hi,
            "smoke_samples": _SMOKE_SAMPLES,
        }

        def setup(program: str) -> None:
            sh.use(program)
            sh.set_uniforms(uniforms)
            sh.set_ivec3("turb_shape", self._turb_shape())
            sh.set_int_array("n_tongues", n_tongues)
            sh.set_int_array("smoke_on", smoke_on)

        setup("base")
        sh.draw()
        if flame_rects:
            setup("flame")
            for f, rect in flame_rects.items():
                sh.set_uniforms({"fire_index": f})
                sh.draw(rect, blend="max")
        if smoke_rects:
            # on a grid of blocks, as the reference (the smoke is smooth at that scale)
            step = max(1, w // _SMOKE_GRID_PX)
            setup("smoke")
            sh.set_uniforms({"grid_step": step})

            def fire_pass(f):
                return lambda: sh.set_uniforms({"fire_index": f})

            sh.smoke_grid(step, [(rect, fire_pass(f)) for f, rect in smoke_rects.items()])
        return sh.read()

    def _turb_shape(self) -> tuple[int, int, int]:
        vol = next(iter(self._flames.values()), None)
        return vol._turbulence.shape if vol is not None else (2, 2, 2)

    def _stacked_turbulence(self, kind: str) -> np.ndarray:
        """Every fire's turbulence lattice, each with its first z plane repeated, along z."""
        nx, ny, nz = self._turb_shape()
        blocks = []
        for fire in self.world.fires:
            owner = (self._flames if kind == "flame" else self._smoke).get(fire.config.fire_id)
            if owner is None:
                blocks.append(np.zeros((nx, ny, nz + 1, 2), np.float32))
                continue
            g = owner._turbulence._grid
            blocks.append(np.concatenate([g, g[:, :, :1]], axis=2))
        if not blocks:
            return np.zeros((2, 2, 2, 2), np.float32)
        return np.concatenate(blocks, axis=2).astype(np.float32)

    def _burn_raster(self, time_s: float) -> tuple[np.ndarray, tuple[float, ...]]:
        """Every lattice fire's burning (bit 0) and burnt (bit 1) cells on one world raster."""
        lattice = [
            f.spread
            for f in self.world.fires
            if hasattr(f.spread, "burning") and hasattr(f.spread, "origin_m")
        ]
        if not lattice:
            return np.zeros((1, 1), np.uint8), (0.0, 0.0, 1.0, 0.0)
        ter = self.world.terrain
        res = lattice[0].resolution_m
        x0, y0 = ter.origin_m
        ny = math.ceil(ter.shape[0] * ter.resolution_m / res)
        nx = math.ceil(ter.shape[1] * ter.resolution_m / res)
        out = np.zeros((ny, nx), np.uint8)
        for sp in lattice:
            off = ((sp.origin_m[0] - x0) / res, (sp.origin_m[1] - y0) / res)
            c0, r0 = round(off[0]), round(off[1])
            if sp.resolution_m != res or abs(off[0] - c0) > 1e-6 or abs(off[1] - r0) > 1e-6:
                raise ValueError(
                    "radiance: the fires' lattices do not share one grid; use method='numpy'"
                )
            state = sp.burning(time_s).astype(np.uint8) | (sp.burnt(time_s).astype(np.uint8) << 1)
            h, w = state.shape
            out[r0 : r0 + h, c0 : c0 + w] |= state[: ny - r0, : nx - c0]
        return out, (x0, y0, res, 1.0)

    def close(self) -> None:
        """Free the shader's GL context (if one was opened)."""
        if self._shader is not None:
            self._shader.close()
            self._shader = None

    def _water_reflection(self, view: np.ndarray, vis: np.ndarray) -> np.ndarray:
        """(N, 3) radiance water reflects towards the camera along rays ``view`` (unit, N x 3).

        The sky in the mirror direction times Fresnel's reflectance at the view angle, plus
        the sun's glint off wind-roughened water: Cox and Munk's (J. Opt. Soc. Am. 44, 1954)
        isotropic slope distribution of variance ``0.003 + 0.00512 U`` (``U`` the wind,
        m/s), giving ``L = E rho_F(omega) p(beta) / (4 cos theta_v cos^4 beta)`` with ``E =
        pi`` (the sun's irradiance in the unit), ``beta`` the tilt of the facet that mirrors
        the sun into the camera, ``omega`` the incidence on it, and the sun's visibility.
        """
        v = -view.astype(np.float64)  # towards the camera
        cos_v = np.clip(v[:, 2], 1e-3, 1.0)
        mirror = np.stack([-v[:, 0], -v[:, 1], v[:, 2]], axis=1)
        sky = self._sky_lookup(mirror) * _fresnel(cos_v)[:, None]
        s = self._sun
        h = v + s[None, :]
        h /= np.linalg.norm(h, axis=1, keepdims=True)
        cos_b = np.clip(h[:, 2], 1e-3, 1.0)
        tan2 = (1.0 - cos_b**2) / cos_b**2
        wind = float(np.hypot(*self.world.config.wind_m_s))
        var = 0.003 + 0.00512 * wind
        pdf = np.exp(-tan2 / var) / (math.pi * var)
        cos_w = np.clip(h @ s, 0.0, 1.0)
        glint = math.pi * _fresnel(cos_w) * pdf / (4.0 * cos_v * cos_b**4) * vis
        return (sky + glint[:, None]).astype(np.float32)

    def _flame_intensity(self, optics: FlameOptics, truth) -> np.ndarray:
        """(3,) the flames' radiant intensity sideways, raw unit x m^2 (the smoke's fire light).

        Their projected area ``D L`` times the mean presence over the tongue's height
        (:func:`scenes.flame_field.intermittency` averaged over 0..2.2 L), the emissivity
        across one diameter per channel, and the mean black-body radiance over the soot's
        temperature distribution at mid-height (64 normal quantiles: the hot tail matters).
        """
        from statistics import NormalDist

        from scenes.flame_field import _SOOT_COOLING_PER_L, _TEMPERATURE_RMS_K, intermittency

        q = np.array([NormalDist().inv_cdf((i + 0.5) / 64) for i in range(64)])
        t_mid = optics.base_temperature_k * (1.0 - _SOOT_COOLING_PER_L * 0.5)
        b = self._table.raw(np.maximum(t_mid + _TEMPERATURE_RMS_K * q, 300.0)).mean(axis=0)
        zz = np.linspace(0.0, 2.2, 45)
        presence = float(intermittency(zz).mean()) * 2.2
        kappa = optics.absorption_per_m * 600.0 / self._lambda
        eps = 1.0 - np.exp(-kappa * max(truth.diameter_m, 0.05))
        area = max(truth.diameter_m, 0.05) * truth.flame_height_m * presence / 2.2
        return (b * eps * area).astype(np.float32)

    def _burn_state(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N,) burning and burnt flags of ground points, from every fire's spread state."""
        burning = np.zeros(xy.shape[0], bool)
        burnt = np.zeros(xy.shape[0], bool)
        t = self.world.time_s
        for fire in self.world.fires:
            sp = fire.spread
            if hasattr(sp, "burning") and hasattr(sp, "origin_m"):
                ny, nx = sp.shape
                c = np.floor((xy[:, 0] - sp.origin_m[0]) / sp.resolution_m).astype(np.intp)
                r = np.floor((xy[:, 1] - sp.origin_m[1]) / sp.resolution_m).astype(np.intp)
                ok = (c >= 0) & (c < nx) & (r >= 0) & (r < ny)
                if not ok.any():
                    continue
                bm, bt = sp.burning(t), sp.burnt(t)
                burning[ok] |= bm[r[ok], c[ok]]
                burnt[ok] |= bt[r[ok], c[ok]]
            else:
                truth = fire.truth(t)
                if truth.burning:
                    rr = np.hypot(*(xy - truth.centre_m[None, :2]).T)
                    burning |= rr <= 0.5 * truth.diameter_m
        return burning, burnt


def _fresnel(cos_i: np.ndarray, n: float = 1.34) -> np.ndarray:
    """Fresnel reflectance of unpolarised light from air into water (index 1.34)."""
    c = np.clip(np.asarray(cos_i, dtype=np.float64), 1e-6, 1.0)
    sin_t2 = (1.0 - c * c) / (n * n)
    ct = np.sqrt(np.maximum(1.0 - sin_t2, 0.0))
    rs = ((c - n * ct) / (c + n * ct)) ** 2
    rp = ((ct - n * c) / (ct + n * c)) ** 2
    return 0.5 * (rs + rp)


def _screen_rect(lo, hi, rot, pos, k, pad: int = 2):
    """Pixel rectangle ``(r0, r1, c0, c1)`` that holds a world box's image, or None if unseen.

    The projections of the box's eight corners, padded; None when the box lies wholly behind
    the camera, the whole image when it straddles the camera's plane (surrounds or touches it).
    """
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                        for z in (lo[2], hi[2])])  # fmt: skip
    cam = (corners - pos) @ np.asarray(rot)
    h, w = k.height_px, k.width_px
    if np.all(cam[:, 2] <= 0.1):
        return None  # wholly behind the camera
    if np.any(cam[:, 2] <= 0.1):
        return 0, h, 0, w
    u = k.fx_px * cam[:, 0] / cam[:, 2] + k.cx_px
    v = k.fy_px * cam[:, 1] / cam[:, 2] + k.cy_px
    c0 = max(int(np.floor(u.min())) - pad, 0)
    c1 = min(int(np.ceil(u.max())) + pad + 1, w)
    r0 = max(int(np.floor(v.min())) - pad, 0)
    r1 = min(int(np.ceil(v.max())) + pad + 1, h)
    if c0 >= c1 or r0 >= r1:
        return None
    return r0, r1, c0, c1


def _sample(image: np.ndarray, fx: np.ndarray, fy: np.ndarray) -> np.ndarray:
    """Bilinear samples of a float32 (H, W) or (H, W, C) image at (N,) pixel coordinates.

    ``cv2.remap`` on maps folded to rows of 1024 (its maps must stay under 32767 a side);
    coordinates beyond the edge take the edge value.
    """
    n = fx.size
    if n == 0:
        return np.zeros((0, *image.shape[2:]), np.float32)
    cols = 1024
    rows = -(-n // cols)
    mx = np.zeros(rows * cols, np.float32)
    my = np.zeros(rows * cols, np.float32)
    mx[:n], my[:n] = fx, fy
    out = cv2.remap(
        image,
        mx.reshape(rows, cols),
        my.reshape(rows, cols),
        cv2.INTER_LINEAR,
        borderMode=cv2.BORDER_REPLICATE,
    )
    return out.reshape(rows * cols, *image.shape[2:])[:n]


def _fade(t: np.ndarray) -> np.ndarray:
    return t * t * t * (t * (t * 6.0 - 15.0) + 10.0)


def _lattice_value(ix: np.ndarray, iy: np.ndarray, seed: int) -> np.ndarray:
    """Uniform values of unit variance at integer lattice points (a 32-bit integer hash)."""
    with np.errstate(over="ignore"):
        h = (ix.astype(np.int64) & 0xFFFFFFFF).astype(np.uint32) * np.uint32(0x9E3779B1)
        h ^= (iy.astype(np.int64) & 0xFFFFFFFF).astype(np.uint32) * np.uint32(0x85EBCA77)
        h ^= np.uint32((seed * 0xC2B2AE3D) & 0xFFFFFFFF)
        h ^= h >> np.uint32(16)
        h *= np.uint32(0x7FEB352D)
        h ^= h >> np.uint32(15)
        h *= np.uint32(0x846CA68B)
        h ^= h >> np.uint32(16)
    u = (h >> np.uint32(8)).astype(np.float64) * (2.0 / 16777216.0) - 1.0
    return u * math.sqrt(3.0)


def _value_noise_std() -> float:
    # Var of (1-s) a + s b per axis, a, b independent of unit variance, s = fade(t) with t
    # uniform: E[(1-s)^2 + s^2]; two axes multiply.
    t = (np.arange(100_000) + 0.5) / 100_000
    s = _fade(t)
    return float(np.mean((1.0 - s) ** 2 + s**2))


_VALUE_NOISE_STD = _value_noise_std()


def value_noise(x: np.ndarray, y: np.ndarray, seed: int) -> np.ndarray:
    """(N,) float32 value noise of unit variance at lattice coordinates ``(x, y)``.

    Hashed lattice values (:func:`_lattice_value`), blended with the quintic fade
    ``6t^5 - 15t^4 + 10t^3`` (Perlin, SIGGRAPH 2002), divided by the blend's own std.
    ``scenes.radiance_gl`` computes the same field.
    """
    x = np.asarray(x, np.float64)
    y = np.asarray(y, np.float64)
    x0, y0 = np.floor(x), np.floor(y)
    sx, sy = _fade(x - x0), _fade(y - y0)
    ix, iy = x0.astype(np.int64), y0.astype(np.int64)
    a = _lattice_value(ix, iy, seed)
    b = _lattice_value(ix + 1, iy, seed)
    c = _lattice_value(ix, iy + 1, seed)
    d = _lattice_value(ix + 1, iy + 1, seed)
    top = a + (b - a) * sx
    bottom = c + (d - c) * sx
    return ((top + (bottom - top) * sy) / _VALUE_NOISE_STD).astype(np.float32)


def world_categories(world) -> tuple[str, ...]:
    """The world's geom category names (index = code in ``world.geom_category``)."""
    from scenes.world import CATEGORIES

    return CATEGORIES


def fire_tongues(fire, time_s: float) -> tuple[list[FlameTongue], FlameOptics]:
    """The tongues of a fire now (its layout from the last geometry update) and its optics."""
    truth = fire.truth(time_s)
    cfg = fire.config
    optics = FlameOptics(
        base_temperature_k=cfg.base_temperature_k,
        tip_temperature_k=cfg.tip_temperature_k,
        absorption_per_m=spectral_soot_absorption(
            cfg.absorption_per_m, cfg.base_temperature_k, 600.0
        ),
        diameter_m=max(truth.diameter_m, 0.05),
        heat_release_kw=truth.heat_release_kw,
    )
    layout = fire.tongue_layout()
    if not truth.burning or layout is None:
        return [], optics
    xy, z0, radius, lean = layout
    tongues = [
        FlameTongue(np.array([x, y, z]), radius, truth.flame_height_m, lean)
        for (x, y), z in zip(xy, z0, strict=True)
    ]
    return tongues, optics


def _geom_points(m: mujoco.MjModel, data: mujoco.MjData, g: int) -> np.ndarray:
    """World points on a geom's surface (mesh vertices, or its primitive's corners)."""
    rot = data.geom_xmat[g].reshape(3, 3)
    pos = data.geom_xpos[g]
    size = m.geom_size[g]
    t = int(m.geom_type[g])
    if t == mujoco.mjtGeom.mjGEOM_MESH:
        mid = int(m.geom_dataid[g])
        a, n = int(m.mesh_vertadr[mid]), int(m.mesh_vertnum[mid])
        local = m.mesh_vert[a : a + n].astype(np.float64)
    elif t == mujoco.mjtGeom.mjGEOM_BOX:
        local = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T * size
    else:
        u = np.array(np.meshgrid([-1, 0, 1], [-1, 0, 1], [-1, 0, 1])).reshape(3, -1).T
        u = u[np.any(u != 0, axis=1)].astype(np.float64)
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        if t == mujoco.mjtGeom.mjGEOM_SPHERE:
            local = u * size[0]
        elif t == mujoco.mjtGeom.mjGEOM_ELLIPSOID:
            local = u * size
        else:  # cylinder, capsule: radius, half-length
            local = np.concatenate([u[:, :2] * size[0], u[:, 2:] * size[1]], axis=1)
    return pos[None, :] + local @ rot.T


def _screen_normals(*, back: np.ndarray, points: np.ndarray, idx: np.ndarray, shape) -> np.ndarray:
    """(N, 3) float32 unit normals of surface pixels from their world points' image gradients.

    Central differences of the back-projected points along the image rows and columns
    (one-sided at edges and where a neighbour is sky), crossed and turned towards the camera.
    """
    h, w = shape
    grid = np.full((h * w, 3), np.nan, np.float64)
    grid[idx] = points
    grid = grid.reshape(h, w, 3)
    du = np.empty_like(grid)
    dv = np.empty_like(grid)
    du[:, 1:-1] = grid[:, 2:] - grid[:, :-2]
    du[:, 0] = grid[:, 1] - grid[:, 0]
    du[:, -1] = grid[:, -1] - grid[:, -2]
    dv[1:-1] = grid[2:] - grid[:-2]
    dv[0] = grid[1] - grid[0]
    dv[-1] = grid[-1] - grid[-2]
    n = np.cross(du, dv).reshape(-1, 3)[idx]
    bad = ~np.all(np.isfinite(n), axis=1) | (np.linalg.norm(n, axis=1) < 1e-12)
    n[bad] = back[None, :] - points[bad]  # facing the camera where no gradient exists
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    towards = np.einsum("ij,ij->i", n, back[None, :] - points) < 0
    n[towards] *= -1.0
    return n.astype(np.float32)
