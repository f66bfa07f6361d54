"""Terrain: digital elevation models (DEMs) and their MuJoCo heightfield.

A :class:`Terrain` holds elevations sampled at the centres of square cells, in the same layout
as the fuser's grid (``fusion.GridGeometry``): sample ``[r, c]`` lies at world ENU
``(x0 + (c + 0.5) res, y0 + (r + 0.5) res)``, row 0 at the south edge. Sources:

* :func:`fractal_terrain`: seeded spectral synthesis (fractional-Brownian relief with a
  roughness and a relief in metres);
* :func:`load_dem`: ``.npy`` / ``.npz`` arrays, 16-bit PNG height maps, GeoTIFF (through the
  optional ``rasterio`` extra);
* :func:`jacksboro_terrain`: the real USGS elevation model shipped in matplotlib's sample data.

:func:`add_heightfield` builds the MuJoCo heightfield (``mujoco.MjSpec``) whose vertices are
exactly the DEM samples: MuJoCo triangulates each quad of four samples, so between samples the
rendered surface departs from the bilinear DEM by at most a quarter of the quad's twist
``|z00 + z11 - z01 - z10|`` (:meth:`Terrain.triangulation_error_bound_m`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import mujoco
import numpy as np

_BASE_DEPTH_M = 5.0  # thickness of the heightfield's solid base below its lowest point
_MIN_RELIEF_M = 1e-3  # MuJoCo needs a positive elevation range; flat terrain gets this
_EARTH_M_PER_DEG = 111_320.0  # metres per degree of latitude (spherical Earth)


class TerrainError(ValueError):
    """A DEM is missing, unreadable or invalid; the message names the file or field."""


@dataclass(frozen=True, eq=False)
class Terrain:
    """Elevations on square cells (module docstring for the layout).

    Attributes:
        elevation_m: (ny, nx) float64 elevations at the cell centres, metres.
        resolution_m: cell side, metres.
        origin_m: ``(x0, y0)`` world ENU metres of the south-west corner of cell (0, 0).
    """

    elevation_m: np.ndarray
    resolution_m: float
    origin_m: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        z = np.asarray(self.elevation_m, dtype=np.float64)
        if z.ndim != 2 or min(z.shape) < 2:
            raise TerrainError(
                f"terrain.elevation_m: need a 2D array of at least 2x2, got {z.shape}"
            )
        if not np.all(np.isfinite(z)):
            raise TerrainError(
                "terrain.elevation_m: contains non-finite values (fill no-data first)"
            )
        res = float(self.resolution_m)
        if not (math.isfinite(res) and res > 0.0):
            raise TerrainError(
                f"terrain.resolution_m: must be finite and > 0, got {self.resolution_m!r}"
            )
        if len(self.origin_m) != 2 or not all(math.isfinite(float(v)) for v in self.origin_m):
            raise TerrainError(f"terrain.origin_m: need two finite numbers, got {self.origin_m!r}")
        z.setflags(write=False)
        object.__setattr__(self, "elevation_m", z)
        object.__setattr__(self, "resolution_m", res)
        object.__setattr__(self, "origin_m", (float(self.origin_m[0]), float(self.origin_m[1])))

    @property
    def shape(self) -> tuple[int, int]:
        """``(ny, nx)``."""
        return self.elevation_m.shape  # type: ignore[return-value]

    @property
    def extent_m(self) -> tuple[float, float, float, float]:
        """``(x_min, x_max, y_min, y_max)`` of the cells, world metres."""
        ny, nx = self.shape
        x0, y0 = self.origin_m
        return x0, x0 + nx * self.resolution_m, y0, y0 + ny * self.resolution_m

    def elevation_at(self, xy_m: np.ndarray) -> np.ndarray:
        """Bilinear elevation between the samples at world points (..., 2) -> (...) metres.

        Points beyond the outermost sample centres take the edge value.
        """
        xy = np.asarray(xy_m, dtype=np.float64)
        ny, nx = self.shape
        fc = np.clip((xy[..., 0] - self.origin_m[0]) / self.resolution_m - 0.5, 0, nx - 1)
        fr = np.clip((xy[..., 1] - self.origin_m[1]) / self.resolution_m - 0.5, 0, ny - 1)
        c0 = np.minimum(np.floor(fc).astype(np.intp), nx - 2)
        r0 = np.minimum(np.floor(fr).astype(np.intp), ny - 2)
        tc, tr = fc - c0, fr - r0
        z = self.elevation_m
        south = z[r0, c0] * (1 - tc) + z[r0, c0 + 1] * tc
        north = z[r0 + 1, c0] * (1 - tc) + z[r0 + 1, c0 + 1] * tc
        return south * (1 - tr) + north * tr

    def triangulation_error_bound_m(self) -> float:
        """Largest gap between the bilinear DEM and MuJoCo's triangulated heightfield, metres."""
        z = self.elevation_m
        twist = z[:-1, :-1] + z[1:, 1:] - z[:-1, 1:] - z[1:, :-1]
        return float(np.max(np.abs(twist))) / 4.0


def fractal_terrain(
    shape: tuple[int, int],
    resolution_m: float,
    relief_m: float,
    roughness: float,
    rng: np.random.Generator,
    origin_m: tuple[float, float] = (0.0, 0.0),
) -> Terrain:
    """Seeded fractal relief by spectral synthesis.

    Gaussian white noise is filtered in the Fourier domain with amplitude ``|k|^-(H + 1)``
    (fractional Brownian surface of Hurst exponent ``H = 1 - roughness``), then scaled so that
    the elevations span exactly ``[0, relief_m]``.

    Args:
        shape: ``(ny, nx)``, at least 2 x 2.
        resolution_m: cell side, metres.
        relief_m: highest minus lowest elevation, metres (>= 0).
        roughness: in [0, 1): 0 is smooth rolling terrain, towards 1 rugged.
        rng: the random stream.
        origin_m: south-west corner, world metres.
    """
    if not (0.0 <= roughness < 1.0):
        raise TerrainError(f"fractal.roughness: must be in [0, 1), got {roughness!r}")
    if not (math.isfinite(relief_m) and relief_m >= 0.0):
        raise TerrainError(f"fractal.relief_m: must be finite and >= 0, got {relief_m!r}")
    ny, nx = shape
    if ny < 2 or nx < 2:
        raise TerrainError(f"fractal.shape: need at least 2 x 2, got {shape!r}")
    hurst = 1.0 - roughness
    ky = np.fft.fftfreq(ny)[:, None]
    kx = np.fft.rfftfreq(nx)[None, :]
    k = np.hypot(kx, ky)
    k[0, 0] = 1.0
    amplitude = k ** -(hurst + 1.0)
    amplitude[0, 0] = 0.0
    noise = np.fft.rfft2(rng.standard_normal((ny, nx)))
    z = np.fft.irfft2(noise * amplitude, s=(ny, nx))
    z -= z.min()
    span = z.max()
    z = z * (relief_m / span) if span > 0 else np.zeros_like(z)
    return Terrain(z, resolution_m, origin_m)


def load_dem(
    path: str | Path,
    *,
    resolution_m: float | None = None,
    origin_m: tuple[float, float] = (0.0, 0.0),
    png_metres_per_unit: float = 0.1,
    png_offset_m: float = 0.0,
) -> Terrain:
    """Load a DEM file.

    Formats, by extension:

    * ``.npy``: a 2D array of elevations (metres); ``resolution_m`` required.
    * ``.npz``: key ``elevation_m`` (or the only array); ``resolution_m`` from the argument or
      the file's key ``resolution_m``.
    * ``.png``: a 16-bit grey height map, ``z = png_offset_m + png_metres_per_unit * value``;
      image row 0 is the *north* edge (as images are drawn); ``resolution_m`` required.
    * ``.tif`` / ``.tiff``: GeoTIFF through ``rasterio`` (``pip install firebench[geotiff]``);
      the resolution comes from the file's transform, which must have square pixels in metres.

    Raises:
        TerrainError: naming the file and what is wrong with it.
    """
    path = Path(path)
    if not path.is_file():
        raise TerrainError(f"{path}: no such DEM file")
    ext = path.suffix.lower()
    if ext in (".tif", ".tiff"):
        z, res = _read_geotiff(path)
        resolution_m = res if resolution_m is None else resolution_m
    elif ext == ".npy":
        z = _np_load(path)
        if not isinstance(z, np.ndarray):
            raise TerrainError(f"{path}: an .npz archive named .npy; rename it")
    elif ext == ".npz":
        data = _np_load(path)
        if not isinstance(data, np.lib.npyio.NpzFile):
            raise TerrainError(f"{path}: a single .npy array named .npz; rename it to .npy")
        with data:
            keys = list(data.files)
            key = "elevation_m" if "elevation_m" in keys else (keys[0] if len(keys) == 1 else None)
            if key is None:
                found = repr(keys[:10])
                found = found if len(found) <= 160 else found[:157] + "..."
                raise TerrainError(f"{path}: needs an 'elevation_m' array (found {found})")
            z = _np_member(path, data, key)
            if resolution_m is None and "resolution_m" in keys:
                r = _np_member(path, data, "resolution_m")
                if r.size != 1 or not np.issubdtype(r.dtype, np.number):
                    raise TerrainError(
                        f"{path}: resolution_m must be one number, got {r.dtype} {r.shape}"
                    )
                resolution_m = float(r.reshape(-1)[0])
    elif ext == ".png":
        _check_png_size(path)
        img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if img is None:
            raise TerrainError(f"{path}: not a readable PNG")
        if img.dtype != np.uint16 or img.ndim != 2:
            raise TerrainError(
                f"{path}: need a 16-bit single-channel PNG, got {img.dtype} {img.shape}"
            )
        z = png_offset_m + png_metres_per_unit * img[::-1].astype(np.float64)
    else:
        raise TerrainError(f"{path}: unsupported DEM format {ext!r} (.npy, .npz, .png, .tif)")
    if resolution_m is None:
        raise TerrainError(f"{path}: resolution_m is not in the file; pass it")
    z = np.asarray(z)
    if not (np.issubdtype(z.dtype, np.integer) or np.issubdtype(z.dtype, np.floating)):
        raise TerrainError(f"{path}: elevations must be numbers, got an array of {z.dtype}")
    if z.ndim != 2:
        raise TerrainError(f"{path}: elevations must be a 2D array, got shape {z.shape}")
    zf = z.astype(np.float64)
    if not np.all(np.isfinite(zf)):
        raise TerrainError(f"{path}: non-finite elevations (NaN or infinity); fill them first")
    if np.abs(zf).max(initial=0.0) > MAX_ELEVATION_M:
        raise TerrainError(
            f"{path}: elevations must lie within +-{MAX_ELEVATION_M:g} m (deeper than the "
            "Mariana Trench or higher than Everest otherwise)"
        )
    try:
        return Terrain(zf, resolution_m, origin_m)
    except TerrainError as exc:
        raise TerrainError(f"{path}: {exc}") from exc


MAX_ELEVATION_M = 11_000.0
"""Largest elevation magnitude accepted, metres (Everest 8849 m, the Challenger Deep 10 935 m)."""

MAX_DEM_BYTES = 256 << 20
"""Largest DEM file read, bytes (a 4096 x 4096 float64 grid is 128 MiB)."""


def _npy_nbytes(f) -> int:
    """The bytes an .npy stream's header declares (shape x item size), without reading it."""
    version = np.lib.format.read_magic(f)
    read = (
        np.lib.format.read_array_header_1_0
        if version == (1, 0)
        else np.lib.format.read_array_header_2_0
    )
    shape, _, dtype = read(f)
    return int(np.prod(shape, dtype=object)) * dtype.itemsize


def _np_load(path: Path):
    """``np.load`` without pickles; every way a file can be unreadable as one TerrainError.

    The arrays' declared sizes are checked from their headers before anything is allocated:
    a 200-byte .npy may declare 10^10 samples, and a small .npz may inflate to gigabytes.
    """
    import io
    import zipfile

    size = path.stat().st_size
    if size > MAX_DEM_BYTES:
        raise TerrainError(f"{path}: {size} bytes, more than the {MAX_DEM_BYTES} read")
    raw = path.read_bytes()
    try:
        if raw.startswith(b"\x93NUMPY"):
            declared = [("array", _npy_nbytes(io.BytesIO(raw)))]
        elif raw.startswith(b"PK"):
            declared = []
            with zipfile.ZipFile(io.BytesIO(raw)) as z:
                for info in z.infolist():
                    declared.append((info.filename, info.file_size))
                    if info.file_size <= MAX_DEM_BYTES:
                        with z.open(info) as member:
                            declared.append((info.filename, _npy_nbytes(member)))
        else:
            declared = []
        for name, nbytes in declared:
            if nbytes > MAX_DEM_BYTES:
                raise TerrainError(
                    f"{path}: {name[:40]!r} holds {nbytes} bytes of data, more than the "
                    f"{MAX_DEM_BYTES} read"
                )
        return np.load(io.BytesIO(raw), allow_pickle=False)  # from memory: no leaked handle
    except TerrainError:
        raise
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, MemoryError, KeyError) as exc:
        raise TerrainError(f"{path}: cannot read as NumPy data ({_short(exc)})") from None


def _np_member(path: Path, data, key: str) -> np.ndarray:
    """One array of an open .npz, a corrupt member (bad CRC, truncated) as a TerrainError."""
    import zipfile

    try:
        return np.asarray(data[key])
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, MemoryError) as exc:
        raise TerrainError(f"{path}: member {key!r} cannot be read ({_short(exc)})") from None


MAX_DEM_SAMPLES = 4096 * 4096
"""Most samples in a PNG DEM (16 bits each decoded, 8 bytes each as elevations)."""


def _check_png_size(path: Path) -> None:
    """The PNG's size from its header (IHDR), before decoding: a small file can be huge."""
    with open(path, "rb") as f:
        head = f.read(24)
    if len(head) < 24 or head[:8] != b"\x89PNG\r\n\x1a\n" or head[12:16] != b"IHDR":
        raise TerrainError(f"{path}: not a PNG file")
    w, h = int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")
    if w * h > MAX_DEM_SAMPLES:
        raise TerrainError(f"{path}: {w} x {h} samples, more than the {MAX_DEM_SAMPLES} read")


def _short(exc: BaseException) -> str:
    text = f"{type(exc).__name__}: {exc}"
    return text if len(text) <= 160 else text[:157] + "..."


def _read_geotiff(path: Path) -> tuple[np.ndarray, float]:
    try:
        import rasterio
    except ImportError as exc:
        raise TerrainError(
            f"{path}: reading GeoTIFF needs the optional extra: pip install 'firebench[geotiff]'"
        ) from exc
    with rasterio.open(path) as src:
        a, _, _, _, e, _ = tuple(src.transform)[:6]
        if abs(abs(a) - abs(e)) > 1e-6 * abs(a):
            raise TerrainError(f"{path}: pixels are not square ({a} x {e})")
        band = src.read(1, masked=True)
        if np.ma.is_masked(band):
            raise TerrainError(f"{path}: has no-data pixels; fill them first")
        z = np.asarray(band, dtype=np.float64)
    return (z[::-1] if e < 0 else z), abs(float(a))


def jacksboro_terrain(resolution_m: float | None = None) -> Terrain:
    """The USGS DEM of the Jacksboro fault (Tennessee) from matplotlib's sample data.

    3 arc-second samples (about 74 m east-west and 93 m north-south there) are resampled
    bilinearly to square cells of ``resolution_m`` (default: the east-west spacing), north up.
    """
    try:
        from matplotlib import cbook
    except ImportError as exc:
        raise TerrainError("jacksboro: needs matplotlib (pip install matplotlib)") from exc
    data = cbook.get_sample_data("jacksboro_fault_dem.npz")
    z = np.asarray(data["elevation"], dtype=np.float64)
    lat = 0.5 * (float(data["ymin"]) + float(data["ymax"]))
    dy = abs(float(data["dy"])) * _EARTH_M_PER_DEG
    dx = abs(float(data["dx"])) * _EARTH_M_PER_DEG * math.cos(math.radians(lat))
    if float(data["ymin"]) > float(data["ymax"]):  # first row is the north edge
        z = z[::-1]
    res = dx if resolution_m is None else float(resolution_m)
    ny = int((z.shape[0] - 1) * dy / res) + 1
    nx = int((z.shape[1] - 1) * dx / res) + 1
    src = Terrain(z, 1.0)  # sample (r, c) at unit spacing; resample in sample coordinates
    xy = np.stack(
        np.meshgrid(np.arange(nx) * res / dx + 0.5, np.arange(ny) * res / dy + 0.5), axis=-1
    )
    return Terrain(src.elevation_at(xy), res)


def add_heightfield(spec: mujoco.MjSpec, terrain: Terrain, name: str = "terrain") -> mujoco.MjsGeom:
    """Add the terrain to a spec as a heightfield geom whose vertices are the DEM samples.

    The heightfield spans the sample centres (not the cell edges): its half-sizes are
    ``(n - 1) * res / 2``, its geom sits at the centre of that span at the lowest elevation, and
    its elevation range is the DEM's relief.

    Returns:
        The heightfield geom (named ``name``; its asset ``name + "_hfield"``).
    """
    z = terrain.elevation_m
    ny, nx = terrain.shape
    z_min = float(z.min())
    relief = max(float(z.max()) - z_min, _MIN_RELIEF_M)
    res = terrain.resolution_m
    hfield = spec.add_hfield(
        name=f"{name}_hfield",
        size=[0.5 * (nx - 1) * res, 0.5 * (ny - 1) * res, relief, _BASE_DEPTH_M],
        nrow=ny,
        ncol=nx,
    )
    hfield.userdata = ((z - z_min) / relief).ravel().tolist()  # row 0 at -y, as in the DEM
    x0, y0 = terrain.origin_m
    centre = [x0 + 0.5 * nx * res, y0 + 0.5 * ny * res, z_min]
    return spec.worldbody.add_geom(
        name=name, type=mujoco.mjtGeom.mjGEOM_HFIELD, hfieldname=f"{name}_hfield", pos=centre
    )
