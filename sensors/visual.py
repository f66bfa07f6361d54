"""Visual camera: MuJoCo's RGB render through a physical camera model (EMVA 1288 linear model).

The chain, in the order light meets it:

1. **Scene radiance.** The renderer's 8-bit sRGB image is inverted to linear RGB with the
   IEC 61966-2-1 sRGB curve (:func:`srgb_to_linear`). Linear values are taken as proportional
   to the scene radiance reaching each pixel; ``photons_per_unit_radiance`` converts one unit
   of linear value into photons per pixel per second. The default is *calibrated* (an
   assumption, not a measurement): an 18 % grey card (linear 0.18, sRGB code 118) at the
   default exposure fills 18 % of the full well, so the fixed tone curve gives it back as
   18 % (an auto-exposed daylight frame; :func:`calibrated_photons_per_unit_radiance`). It is
   a property of the scene and the optics, so a longer ``exposure_s`` gives a brighter image,
   as a real camera does; only linear values above 1 (flame cores) saturate. (At 40 % fill the
   sky and flames saturated and sunlit dry grass turned fire-coloured under Chen's rule.)
2. **Optics.** Optional radial distortion (OpenCV's ``k1``, ``k2``; :func:`distort`), a
   Gaussian point-spread function (:func:`apply_blur`), and natural vignetting, the
   ``cos^4`` law of the field angle (:func:`vignetting_map`).
3. **Detection** after the EMVA 1288 linear model (EMVA Standard 1288, release 3.1/4.0,
   "linear model"): mean electrons ``mu_e = eta mu_p + mu_d`` with the quantum efficiency
   ``eta``, the photons ``mu_p`` of the exposure and the dark electrons ``mu_d``
   (:func:`expected_electrons`); Poisson shot noise on ``mu_e``, the full-well clip, Gaussian
   read noise ``sigma_read`` (electrons), the conversion gain ``K`` (DN per electron), a black
   level, rounding to integer DN and the ADC range (:func:`emva_noise`). Hence
   ``mean DN = K mu_e + black`` and ``var DN = K^2 (mu_e + sigma_read^2) + 1/12`` (the 1/12
   DN^2 of uniform quantisation), the model that ``tests/sensors/test_visual.py`` checks.
4. **Output.** The DN image normalised by a **fixed** white level (default: the DN of a full
   well; never the frame's maximum), the sRGB curve, 8 bits (:func:`tone_map`), and optional
   JPEG compression (:func:`jpeg_roundtrip`).

Simplifications, stated: each of R, G and B is a full-resolution channel with one quantum
efficiency (no Bayer mosaic, demosaicing or colour matrix); shot noise above
``_EXACT_POISSON_BELOW_E`` electrons is drawn as a Gaussian of the Poisson's mean and variance
(see :func:`emva_noise`); the full-well clip then applies to shot plus read noise together;
Gaussian draws come from a 2^16-level inverse-CDF table (exact mean and variance, tails cut at
4.33 sigma).

Distortion and the fuser: the fuser's pinhole (``fusion.PinholeCamera``) does not model lens
distortion yet. With non-zero ``k1`` / ``k2`` the camera's images are distorted, so anything
derived from them (the fire segmentation) must be brought back to the pinhole geometry with
:func:`undistort_image` (``nearest=True`` for binary masks) before it reaches the fuser.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache
from statistics import NormalDist

import cv2
import numpy as np

from scenes.cameras import CameraIntrinsics
from scenes.spectral import SpectralResponse
from sensors.colour import NIKON_D5100
from sensors.errors import SensorError
from sensors.exposure import (
    ExposureControl,
    apply_glare,
    metered_luminance,
    motion_blur,
    next_exposure_s,
    unit_photon_rate,
)

__all__ = [
    "DEFAULT_VISUAL",
    "RadianceCapture",
    "VisualCamera",
    "VisualCameraModel",
    "apply_blur",
    "calibrated_photons_per_unit_radiance",
    "distort",
    "distortion_maps",
    "emva_noise",
    "expected_electrons",
    "jpeg_roundtrip",
    "linear_to_srgb",
    "srgb_to_linear",
    "tone_map",
    "undistort_image",
    "undistortion_maps",
    "vignetting_map",
]

# Shot noise: Poisson(mu) is drawn exactly below this many electrons and as N(mu, mu) above.
# Mean and variance are exact either way; the Gaussian drops the Poisson's skewness
# 1/sqrt(mu) <= 0.18 (and, with 3 e- of read noise added, the sum's skewness is <= 0.13 at any
# mu). numpy's Poisson sampler costs ~50 ms per 640x480x3 frame on the reference machine, the
# Gaussians of _standard_normal ~4 ms, which is what keeps a capture within its 20 ms.
_EXACT_POISSON_BELOW_E = 30.0
_MID_GREY_LINEAR = 0.18  # an 18 % grey card (sRGB 8-bit code 118)
# its default share of the full well: the tone curve gives it back as 18 % (sRGB 118), as an
# auto-exposed camera would (a brighter exposure turns dry grass fire-coloured)
_MID_GREY_FILL = 0.18


# ------------------------------------------------------------------------ sRGB (IEC 61966-2-1)


def _srgb_decode(c: np.ndarray) -> np.ndarray:
    c = np.clip(c, 0.0, 1.0)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def _srgb_encode(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return np.clip(np.where(x <= 0.0031308, 12.92 * x, 1.055 * x ** (1.0 / 2.4) - 0.055), 0, 1)


_SRGB8_TO_LINEAR = _srgb_decode(np.arange(256) / 255.0).astype(np.float32)


def srgb_to_linear(srgb: np.ndarray) -> np.ndarray:
    """sRGB-encoded values to linear light (IEC 61966-2-1 piecewise curve).

    Args:
        srgb: ``uint8`` codes (0..255, divided by 255) or floats in [0, 1] (clipped to it).

    Returns:
        float32 linear values in [0, 1], same shape.

    Raises:
        SensorError: for NaN or other non-finite floats, or an integer type other than uint8.
    """
    a = np.asarray(srgb)
    if a.dtype == np.uint8:
        if a.ndim == 0:
            return np.float32(_SRGB8_TO_LINEAR[int(a)])
        out = cv2.LUT(np.ascontiguousarray(a), _SRGB8_TO_LINEAR)
        return out if out.shape == a.shape else np.take(_SRGB8_TO_LINEAR, a)
    if not np.issubdtype(a.dtype, np.floating):
        raise SensorError(f"srgb: need uint8 codes or floats in [0, 1], got dtype {a.dtype}")
    if not np.all(np.isfinite(a)):
        raise SensorError("srgb: values must be finite")
    return _srgb_decode(a.astype(np.float64)).astype(np.float32)


def linear_to_srgb(linear: np.ndarray) -> np.ndarray:
    """Linear light to sRGB-encoded values (IEC 61966-2-1), the inverse of :func:`srgb_to_linear`.

    Args:
        linear: floats; clipped to [0, 1] (1 is the white level).

    Returns:
        float32 sRGB values in [0, 1], same shape.

    Raises:
        SensorError: for non-finite values.
    """
    a = np.asarray(linear, dtype=np.float64)
    if not np.all(np.isfinite(a)):
        raise SensorError("linear: values must be finite")
    return _srgb_encode(a).astype(np.float32)


# ------------------------------------------------------------------------ the model


def _finite(name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise SensorError(f"{name}: must be a real number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise SensorError(f"{name}: must be finite, got {value!r}")
    return v


def _positive(name: str, value: object) -> float:
    v = _finite(name, value)
    if v <= 0.0:
        raise SensorError(f"{name}: must be > 0, got {value!r}")
    return v


def _non_negative(name: str, value: object) -> float:
    v = _finite(name, value)
    if v < 0.0:
        raise SensorError(f"{name}: must be >= 0, got {value!r}")
    return v


def _integer(name: str, value: object, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or not lo <= value <= hi:
        raise SensorError(f"{name}: must be an integer in [{lo}, {hi}], got {value!r}")
    return int(value)


def calibrated_photons_per_unit_radiance(
    exposure_s: float,
    quantum_efficiency: float,
    full_well_e: float,
    dark_current_e_per_s: float = 0.0,
    *,
    grey_linear: float = _MID_GREY_LINEAR,
    fill_fraction: float = _MID_GREY_FILL,
) -> float:
    """The radiance scale at which a grey of linear value ``grey_linear`` fills ``fill_fraction``.

    Solves ``eta * s * grey_linear * t + dark * t = fill_fraction * full_well`` for ``s``.

    Args:
        exposure_s: exposure time ``t``, seconds.
        quantum_efficiency: ``eta``, electrons per photon.
        full_well_e: full-well capacity, electrons.
        dark_current_e_per_s: dark current, electrons per second.
        grey_linear: the grey's linear value (0.18: an 18 % grey card).
        fill_fraction: the share of the full well it fills.

    Returns:
        photons per pixel per second per unit of linear value.

    Raises:
        SensorError: for non-physical arguments (named), or a dark signal alone above the fill.
    """
    t = _positive("exposure_s", exposure_s)
    eta = _positive("quantum_efficiency", quantum_efficiency)
    fw = _positive("full_well_e", full_well_e)
    dark = _non_negative("dark_current_e_per_s", dark_current_e_per_s)
    grey = _positive("grey_linear", grey_linear)
    fill = _positive("fill_fraction", fill_fraction)
    signal_e = fill * fw - dark * t
    if signal_e <= 0.0:
        raise SensorError(
            f"fill_fraction: the dark signal {dark * t!r} e- alone exceeds {fill!r} of the "
            "full well"
        )
    return signal_e / (eta * grey * t)


_ADC_BITS = 12
_FULL_WELL_E = 10_000.0
_QE = 0.6
_EXPOSURE_S = 2e-3
_DARK_E_PER_S = 20.0  # a small CMOS at room temperature (tens of e-/s)


@dataclass(frozen=True)
class VisualCameraModel:
    """Physical parameters of the visual camera (defaults: a typical 1/2.3" CMOS sensor).

    Attributes:
        exposure_s: exposure (integration) time, seconds (> 0).
        quantum_efficiency: electrons per incident photon, in (0, 1].
        full_well_e: full-well capacity, electrons (> 0); the collected charge saturates there.
        read_noise_e: temporal dark (read) noise, electrons rms (>= 0).
        dark_current_e_per_s: dark current, electrons per second (>= 0).
        gain_dn_per_e: overall system gain ``K``, digital numbers per electron (> 0); the
            default ``(2^12 - 1) / 10 000`` fills the 12-bit range at full well.
        adc_bits: ADC resolution, bits (1..16); DN lie in ``[0, 2^adc_bits - 1]``.
        photons_per_unit_radiance: photons per pixel per second for one unit of the renderer's
            linear RGB (the scene-radiance scale, > 0). The default is calibrated so that an
            18 % grey (linear 0.18) fills 18 % of the full well at the default exposure, see
            :func:`calibrated_photons_per_unit_radiance`.
        blur_sigma_px: standard deviation of the Gaussian optics PSF, pixels (>= 0; 0: none).
        vignetting: strength ``s`` of the natural vignetting (>= 0): relative illumination
            ``cos(theta)^(4 s)`` of the field angle ``theta`` (1: the ``cos^4`` law, 0: none).
        k1: radial distortion coefficient (OpenCV model, ``x_d = x (1 + k1 r^2 + k2 r^4)`` in
            normalised coordinates; negative: barrel).
        k2: fourth-order radial distortion coefficient.
        black_level_dn: DN offset (pedestal) added before the ADC clip (>= 0, below the range).
        white_level_dn: the DN that :func:`tone_map` maps to output white; None: the DN of a
            full well (``K * full_well_e + black_level_dn``, at most the ADC maximum). Fixed:
            the output is never normalised by the frame's maximum.
        tone: output curve, ``"srgb"`` (IEC 61966-2-1) or ``"linear"``.
        jpeg_quality: None (no compression) or the JPEG quality, 1..100.
        f_number: the lens's f-number (radiance path: photons from the camera equation).
        pixel_pitch_um: the pixel's side, micrometres (1.55: a 12 MP 1/2.3" sensor, the
            class of small gimbal cameras, e.g. f/2.8 behind 1.55 um pixels).
        lens_transmission: share of the light the lens passes.
        glare_fraction: veiling glare index of the lens (ISO 9358; 1-4 % for camera lenses).
        glare_r0_px: core radius of the glare tail, pixels.
        exposure: the auto-exposure (:class:`sensors.exposure.ExposureControl`).
    """

    exposure_s: float = _EXPOSURE_S
    quantum_efficiency: float = _QE
    full_well_e: float = _FULL_WELL_E
    read_noise_e: float = 3.0
    dark_current_e_per_s: float = _DARK_E_PER_S
    gain_dn_per_e: float = (2**_ADC_BITS - 1) / _FULL_WELL_E
    adc_bits: int = _ADC_BITS
    photons_per_unit_radiance: float = calibrated_photons_per_unit_radiance(
        _EXPOSURE_S, _QE, _FULL_WELL_E, _DARK_E_PER_S
    )
    blur_sigma_px: float = 0.6
    vignetting: float = 1.0
    k1: float = 0.0
    k2: float = 0.0
    black_level_dn: float = 0.0
    white_level_dn: float | None = None
    tone: str = "srgb"
    jpeg_quality: int | None = None
    f_number: float = 2.8
    pixel_pitch_um: float = 1.55
    lens_transmission: float = 0.9
    glare_fraction: float = 0.02
    glare_r0_px: float = 2.0
    exposure: ExposureControl = field(default_factory=ExposureControl)

    def __post_init__(self) -> None:
        for name in ("exposure_s", "full_well_e", "gain_dn_per_e", "photons_per_unit_radiance"):
            object.__setattr__(self, name, _positive(name, getattr(self, name)))
        for name in ("read_noise_e", "dark_current_e_per_s", "blur_sigma_px", "vignetting"):
            object.__setattr__(self, name, _non_negative(name, getattr(self, name)))
        for name in ("k1", "k2"):
            object.__setattr__(self, name, _finite(name, getattr(self, name)))
        qe = _finite("quantum_efficiency", self.quantum_efficiency)
        if not 0.0 < qe <= 1.0:
            raise SensorError(f"quantum_efficiency: must be in (0, 1], got {qe!r}")
        object.__setattr__(self, "quantum_efficiency", qe)
        bits = _integer("adc_bits", self.adc_bits, 1, 16)
        object.__setattr__(self, "adc_bits", bits)
        max_dn = 2**bits - 1
        black = _non_negative("black_level_dn", self.black_level_dn)
        if black >= max_dn:
            raise SensorError(
                f"black_level_dn: must be below the ADC maximum {max_dn}, got {black}"
            )
        object.__setattr__(self, "black_level_dn", black)
        if self.white_level_dn is not None:
            white = _finite("white_level_dn", self.white_level_dn)
            if not black < white <= max_dn:
                raise SensorError(
                    f"white_level_dn: must lie in (black_level_dn={black}, {max_dn}], got {white}"
                )
            object.__setattr__(self, "white_level_dn", white)
        for name in ("f_number", "pixel_pitch_um", "glare_r0_px"):
            object.__setattr__(self, name, _positive(name, getattr(self, name)))
        lt = _finite("lens_transmission", self.lens_transmission)
        if not 0.0 < lt <= 1.0:
            raise SensorError(f"lens_transmission: must be in (0, 1], got {lt!r}")
        gf = _finite("glare_fraction", self.glare_fraction)
        if not 0.0 <= gf < 1.0:
            raise SensorError(f"glare_fraction: must be in [0, 1), got {gf!r}")
        if not isinstance(self.exposure, ExposureControl):
            raise SensorError(f"exposure: need an ExposureControl, got {self.exposure!r}")
        if self.tone not in ("srgb", "linear"):
            raise SensorError(f"tone: must be 'srgb' or 'linear', got {self.tone!r}")
        if self.jpeg_quality is not None:
            object.__setattr__(
                self, "jpeg_quality", _integer("jpeg_quality", self.jpeg_quality, 1, 100)
            )

    @property
    def max_dn(self) -> int:
        """The ADC's largest code, ``2^adc_bits - 1``."""
        return 2**self.adc_bits - 1

    @property
    def white_dn(self) -> float:
        """The white level :func:`tone_map` uses (``white_level_dn`` or that of a full well)."""
        if self.white_level_dn is not None:
            return self.white_level_dn
        return min(self.gain_dn_per_e * self.full_well_e + self.black_level_dn, self.max_dn)

    @property
    def electrons_per_unit_linear(self) -> float:
        """Signal electrons of one unit of linear value in one exposure (``eta s t``)."""
        return self.quantum_efficiency * self.photons_per_unit_radiance * self.exposure_s

    @property
    def dark_electrons(self) -> float:
        """Mean dark electrons of one exposure (``mu_d = dark current * t``)."""
        return self.dark_current_e_per_s * self.exposure_s

    @property
    def distorted(self) -> bool:
        """Whether the lens has radial distortion (``k1`` or ``k2`` non-zero)."""
        return self.k1 != 0.0 or self.k2 != 0.0


DEFAULT_VISUAL = VisualCameraModel()
"""A typical 1/2.3" CMOS: QE 0.6, 10 000 e- full well, 3 e- read noise, 12 bits filled at full
well, 2 ms exposure, 0.6 px blur, cos^4 vignetting, no distortion, no JPEG."""


# ------------------------------------------------------------------------ optics


def _normalised_grid(intrinsics: CameraIntrinsics) -> tuple[np.ndarray, np.ndarray]:
    k = intrinsics
    x = (np.arange(k.width_px, dtype=np.float64) - k.cx_px) / k.fx_px
    y = (np.arange(k.height_px, dtype=np.float64) - k.cy_px) / k.fy_px
    return np.meshgrid(x, y)


def _check_intrinsics(intrinsics: object) -> CameraIntrinsics:
    if not isinstance(intrinsics, CameraIntrinsics):
        raise SensorError(f"intrinsics: need scenes.CameraIntrinsics, got {type(intrinsics)!r}")
    return intrinsics


def _radial(r: np.ndarray, k1: float, k2: float) -> np.ndarray:
    r2 = r * r
    return r * (1.0 + k1 * r2 + k2 * r2 * r2)


def _radial_slope(r: np.ndarray, k1: float, k2: float) -> np.ndarray:
    r2 = r * r
    return 1.0 + 3.0 * k1 * r2 + 5.0 * k2 * r2 * r2


def _monotonic_radius(intrinsics: CameraIntrinsics, k1: float, k2: float) -> float:
    """The radius up to which ``r -> r (1 + k1 r^2 + k2 r^4)`` rises; checked over the field."""
    x, y = _normalised_grid(intrinsics)
    r_corner = float(np.sqrt(x * x + y * y).max())
    r = np.linspace(0.0, 4.0 * r_corner, 8193)
    falling = np.flatnonzero(_radial_slope(r, k1, k2) <= 0.0)
    if falling.size:  # rising up to r_mono: need the field inside and reached before it
        r_mono = float(r[falling[0]])
        ok = r_mono > r_corner and float(_radial(np.array(r_mono), k1, k2)) > r_corner
    else:
        r_mono = math.inf
        ok = float(_radial(r[-1:], k1, k2)[0]) > r_corner
    if not ok:
        raise SensorError(
            f"k1, k2: distortion ({k1!r}, {k2!r}) folds over within the image field "
            f"(corner radius {r_corner:.3f} in normalised coordinates); it cannot be inverted"
        )
    return r_mono


def vignetting_map(
    intrinsics: CameraIntrinsics, strength: float, *, k1: float = 0.0, k2: float = 0.0
) -> np.ndarray:
    """Relative illumination of natural vignetting, ``cos(theta)^(4 strength)``.

    ``theta`` is the field angle of the ray a pixel centre sees, from the pinhole intrinsics:
    ``tan(theta)^2 = x^2 + y^2`` with ``x = (u - cx) / fx``, ``y = (v - cy) / fy``, so that
    ``cos(theta)^4 = (1 + tan(theta)^2)^-2`` (the ``cos^4`` law of radiometry: the irradiance
    on the sensor falls with the fourth power of the cosine of the field angle). With lens
    distortion the ray of a (distorted) sensor pixel is that of its undistorted position
    (:func:`distortion_maps`).

    Args:
        intrinsics: the camera.
        strength: exponent scale ``s >= 0`` (1: ``cos^4``, 0: a flat map, 2: ``cos^8``).
        k1: second-order radial distortion coefficient of the lens (OpenCV).
        k2: fourth-order radial distortion coefficient.

    Returns:
        (H, W) float32 in (0, 1] over the sensor's pixels, read-only (cached).

    Raises:
        SensorError: for a negative or non-finite ``strength``, wrong intrinsics, or folding
            distortion.
    """
    k, k1, k2 = _distortion_args(intrinsics, k1, k2)
    return _vignetting_map(k, _non_negative("vignetting", strength), k1, k2)


@lru_cache(maxsize=16)
def _vignetting_map(k: CameraIntrinsics, s: float, k1: float, k2: float) -> np.ndarray:
    if k1 == 0.0 and k2 == 0.0:
        x, y = _normalised_grid(k)
    else:
        mx, my = _distortion_maps(k, k1, k2)
        x = (mx.astype(np.float64) - k.cx_px) / k.fx_px
        y = (my.astype(np.float64) - k.cy_px) / k.fy_px
    out = ((1.0 + x * x + y * y) ** (-2.0 * s)).astype(np.float32)
    out.setflags(write=False)
    return out


def _gaussian_ksize(sigma_px: float) -> int:
    return 2 * math.ceil(3.0 * sigma_px) + 1  # the kernel reaches 3 sigma (99.7 %)


def apply_blur(image: np.ndarray, sigma_px: float) -> np.ndarray:
    """Convolve with a Gaussian point-spread function (the optics' blur).

    The kernel is the normalised Gaussian sampled at pixel centres, out to at least 3 sigma
    (normalised: it preserves a flat field and the mean); borders reflect (OpenCV
    ``BORDER_REFLECT_101``).

    Args:
        image: (H, W) or (H, W, C) image; float32 is kept, other types become float32.
        sigma_px: PSF standard deviation, pixels (0: a copy).

    Returns:
        float32 image, same shape.

    Raises:
        SensorError: for a negative or non-finite ``sigma_px``.
    """
    s = _non_negative("blur_sigma_px", sigma_px)
    img = np.asarray(image, dtype=np.float32)
    if s == 0.0:
        return img.copy()
    ks = _gaussian_ksize(s)
    return cv2.GaussianBlur(
        np.ascontiguousarray(img), (ks, ks), s, sigmaY=s, borderType=cv2.BORDER_REFLECT_101
    )


def _distortion_args(
    intrinsics: object, k1: float, k2: float
) -> tuple[CameraIntrinsics, float, float]:
    k = _check_intrinsics(intrinsics)
    return k, _finite("k1", k1), _finite("k2", k2)


def _pixel_maps(intrinsics: CameraIntrinsics, x: np.ndarray, y: np.ndarray):
    k = intrinsics
    mx = (k.fx_px * x + k.cx_px).astype(np.float32)
    my = (k.fy_px * y + k.cy_px).astype(np.float32)
    mx.setflags(write=False)
    my.setflags(write=False)
    return mx, my


def distortion_maps(
    intrinsics: CameraIntrinsics, k1: float, k2: float
) -> tuple[np.ndarray, np.ndarray]:
    """For each pixel of the distorted (sensor) image, where it lies in the ideal pinhole image.

    Inverts ``r_d = r (1 + k1 r^2 + k2 r^4)`` per pixel by Newton's method (radial distortion
    only moves points along their radius).

    Args:
        intrinsics: the camera (shared by the ideal and the distorted image).
        k1: second-order radial coefficient (OpenCV).
        k2: fourth-order radial coefficient.

    Returns:
        ``(map_x, map_y)``: (H, W) float32 pixel coordinates in the ideal image (read-only),
        as ``cv2.remap`` takes them.

    Raises:
        SensorError: for distortion that folds over within the field (naming ``k1, k2``).
    """
    return _distortion_maps(*_distortion_args(intrinsics, k1, k2))


@lru_cache(maxsize=8)
def _distortion_maps(k: CameraIntrinsics, k1: float, k2: float):
    r_mono = _monotonic_radius(k, k1, k2)
    xd, yd = _normalised_grid(k)
    rd = np.sqrt(xd * xd + yd * yd)
    ru = rd.copy()
    hi = min(r_mono, 1e6)
    for _ in range(50):
        step = (_radial(ru, k1, k2) - rd) / _radial_slope(ru, k1, k2)
        ru = np.clip(ru - step, 0.0, hi)
        if float(np.abs(step).max()) < 1e-12:
            break
    if float(np.abs(_radial(ru, k1, k2) - rd).max()) > 1e-9:  # pragma: no cover - guarded above
        raise SensorError(f"k1, k2: distortion ({k1!r}, {k2!r}) could not be inverted")
    scale = np.divide(ru, rd, out=np.ones_like(rd), where=rd > 0.0)
    return _pixel_maps(k, xd * scale, yd * scale)


def undistortion_maps(
    intrinsics: CameraIntrinsics, k1: float, k2: float
) -> tuple[np.ndarray, np.ndarray]:
    """For each pixel of the ideal pinhole image, where it lies in the distorted image.

    The forward OpenCV model, as ``cv2.initUndistortRectifyMap`` with ``R = I`` and ``P = K``.

    Args:
        intrinsics: the camera.
        k1: second-order radial coefficient.
        k2: fourth-order radial coefficient.

    Returns:
        ``(map_x, map_y)``: (H, W) float32 pixel coordinates in the distorted image (read-only).

    Raises:
        SensorError: for distortion that folds over within the field.
    """
    return _undistortion_maps(*_distortion_args(intrinsics, k1, k2))


@lru_cache(maxsize=8)
def _undistortion_maps(k: CameraIntrinsics, k1: float, k2: float):
    _monotonic_radius(k, k1, k2)
    x, y = _normalised_grid(k)
    r2 = x * x + y * y
    f = 1.0 + k1 * r2 + k2 * r2 * r2
    return _pixel_maps(k, x * f, y * f)


def _check_image_for(image: object, intrinsics: CameraIntrinsics, name: str) -> np.ndarray:
    if not isinstance(image, np.ndarray):
        raise SensorError(f"{name}: need a numpy array, got {type(image)!r}")
    expect = (intrinsics.height_px, intrinsics.width_px)
    if image.ndim not in (2, 3) or image.shape[:2] != expect:
        raise SensorError(
            f"{name}: shape {image.shape} does not match the camera's {expect[1]}x{expect[0]} "
            f"(need (H, W) or (H, W, C) with H={expect[0]}, W={expect[1]})"
        )
    return image


_REMAP_DTYPES = (np.bool_, np.uint8, np.uint16, np.int16, np.float32, np.float64)


def _remap(image: np.ndarray, maps, nearest: bool, border: int) -> np.ndarray:
    if image.dtype.type not in _REMAP_DTYPES:
        raise SensorError(
            f"image: dtype {image.dtype} not supported (bool, uint8, uint16, int16, float32, "
            "float64)"
        )
    interp = cv2.INTER_NEAREST if nearest else cv2.INTER_LINEAR
    as_bool = image.dtype == np.bool_
    src = image.astype(np.uint8) if as_bool else np.ascontiguousarray(image)
    out = cv2.remap(src, maps[0], maps[1], interp, borderMode=border, borderValue=0)
    if out.ndim < image.ndim:  # cv2 drops a single trailing channel
        out = out[..., None]
    return out.astype(bool) if as_bool else out


def distort(
    image: np.ndarray,
    intrinsics: CameraIntrinsics,
    k1: float,
    k2: float,
    *,
    nearest: bool = False,
) -> np.ndarray:
    """Resample an ideal pinhole image (the render) into the distorted image a real lens gives.

    Pixels whose ideal position falls outside the render (the corners under barrel
    distortion) repeat the nearest border pixel: the render holds no rays beyond its field.

    Args:
        image: (H, W) or (H, W, C) array of the camera's size (bool, uint8, float32...).
        intrinsics: the camera.
        k1: second-order radial coefficient (OpenCV).
        k2: fourth-order radial coefficient.
        nearest: nearest-neighbour sampling (for labels and masks) instead of bilinear.

    Returns:
        the distorted image, same shape and dtype.

    Raises:
        SensorError: for a size that does not match the intrinsics, or folding distortion.
    """
    k, k1, k2 = _distortion_args(intrinsics, k1, k2)
    img = _check_image_for(image, k, "image")
    if k1 == 0.0 and k2 == 0.0:
        return img.copy()
    return _remap(img, _distortion_maps(k, k1, k2), nearest, cv2.BORDER_REPLICATE)


def undistort_image(
    image: np.ndarray,
    intrinsics: CameraIntrinsics,
    k1: float,
    k2: float,
    *,
    nearest: bool = False,
) -> np.ndarray:
    """Bring a distorted camera image (or its segmentation) back to the ideal pinhole geometry.

    The fuser's pinhole does not model distortion; segmentations of a distorted camera must
    pass through here (``nearest=True`` for binary masks) before the fuser projects them.
    Ideal pixels that the sensor did not see become 0 (black, or "no detection").

    Args:
        image: (H, W) or (H, W, C) array of the camera's size (bool, uint8, float32...).
        intrinsics: the camera.
        k1: second-order radial coefficient (OpenCV).
        k2: fourth-order radial coefficient.
        nearest: nearest-neighbour sampling (for labels and masks) instead of bilinear.

    Returns:
        the undistorted image, same shape and dtype.

    Raises:
        SensorError: for a size that does not match the intrinsics, or folding distortion.
    """
    k, k1, k2 = _distortion_args(intrinsics, k1, k2)
    img = _check_image_for(image, k, "image")
    if k1 == 0.0 and k2 == 0.0:
        return img.copy()
    return _remap(img, _undistortion_maps(k, k1, k2), nearest, cv2.BORDER_CONSTANT)


# ------------------------------------------------------------------------ detection (EMVA 1288)


def _check_model(model: object) -> VisualCameraModel:
    if not isinstance(model, VisualCameraModel):
        raise SensorError(f"model: need a VisualCameraModel, got {type(model)!r}")
    return model


def _gain_map(model: VisualCameraModel, relative_illumination, shape) -> np.ndarray | np.float32:
    """Electrons per unit linear value per pixel, broadcast to ``shape`` (or a scalar)."""
    scale = np.float32(model.electrons_per_unit_linear)
    if relative_illumination is None:
        return scale
    ri = np.asarray(relative_illumination, dtype=np.float32)
    if len(shape) == 3:
        ri = ri[..., None]
    return np.ascontiguousarray(np.broadcast_to(ri * scale, shape), dtype=np.float32)


def _electrons(linear: np.ndarray, gain, dark_e: float) -> np.ndarray:
    if isinstance(gain, np.ndarray):
        out = cv2.multiply(linear, gain)
    else:
        out = linear * gain
    out += np.float32(dark_e)
    return out


def expected_electrons(
    linear_rgb: np.ndarray,
    model: VisualCameraModel,
    *,
    relative_illumination: np.ndarray | None = None,
) -> np.ndarray:
    """Mean electrons per pixel of one exposure, ``mu_e = eta mu_p + mu_d`` (EMVA 1288).

    ``mu_p = photons_per_unit_radiance * linear * relative_illumination * exposure_s`` photons,
    ``mu_d = dark_current_e_per_s * exposure_s``.

    Args:
        linear_rgb: linear scene values (>= 0), any shape; (H, W, C) with a map below.
        model: the camera.
        relative_illumination: optional (H, W) factor of the optics (:func:`vignetting_map`).

    Returns:
        float32 mean electrons (signal plus dark, before any clipping), same shape.

    Raises:
        SensorError: for negative or non-finite values, or a map of the wrong shape.
    """
    m = _check_model(model)
    lin = np.asarray(linear_rgb, dtype=np.float32)
    if lin.ndim:
        lin = np.ascontiguousarray(lin)
    if not np.all(np.isfinite(lin)) or (lin.size and float(lin.min()) < 0.0):
        raise SensorError("linear_rgb: values must be finite and >= 0")
    if relative_illumination is not None:
        ri = np.asarray(relative_illumination)
        if lin.ndim not in (2, 3) or ri.shape != lin.shape[:2]:
            raise SensorError(
                f"relative_illumination: shape {ri.shape} does not match the image {lin.shape}"
            )
    return _electrons(lin, _gain_map(m, relative_illumination, lin.shape), m.dark_electrons)


def _normal_table() -> np.ndarray:
    """Quantiles of N(0, 1) at ``(i + 0.5) / 2^16``, rescaled to unit variance (symmetric)."""
    inv = NormalDist().inv_cdf
    half = np.array([inv((i + 0.5) / _NORMAL_LEVELS) for i in range(_NORMAL_LEVELS // 2)])
    table = np.concatenate([half, -half[::-1]])
    return (table / np.sqrt(np.mean(table**2))).astype(np.float32)


_NORMAL_LEVELS = 2**16
_NORMAL_TABLE = _normal_table()


def _standard_normal(rng: np.random.Generator, n: int) -> np.ndarray:
    """``n`` standard-normal draws by inverse-CDF lookup of uniform 16-bit integers.

    Exact mean (0) and variance (1); 65 536 levels, spaced 4e-5 sigma at the centre, the
    tails cut at 4.33 sigma (a normal goes beyond with probability 1.5e-5). Three times
    faster than ``Generator.standard_normal`` (float32) on the reference machine.
    """
    return np.take(_NORMAL_TABLE, rng.integers(0, _NORMAL_LEVELS, n, dtype=np.uint16))


def _emva_noise(
    mu: np.ndarray, model: VisualCameraModel, rng: np.random.Generator, exact_below_e: float
) -> np.ndarray:
    """Noise for mean electrons ``mu`` (float32), as integer DN (uint16, same shape)."""
    flat = np.ascontiguousarray(mu, dtype=np.float32).reshape(-1)
    z = _standard_normal(rng, flat.size)
    e = flat + np.float32(model.read_noise_e**2)
    np.sqrt(e, out=e)  # the standard deviation of shot plus read noise
    e *= z
    e += flat
    if flat.size and float(flat.min()) < exact_below_e:
        low = np.flatnonzero(flat < exact_below_e)  # exact Poisson where a Gaussian is poor
        shot = np.minimum(rng.poisson(flat[low].astype(np.float64)), model.full_well_e)
        e[low] = shot + np.float32(model.read_noise_e) * z[low]
    # DN = floor(K min(e, FW) + black + 1/2), within [0, max_dn]: min(e, FW) K + c equals
    # min(e K + c, FW K + c), so the full-well clip joins the ADC clip.
    c = model.black_level_dn + 0.5
    e *= np.float32(model.gain_dn_per_e)
    e += np.float32(c)
    np.clip(
        e, 0.0, np.float32(min(model.full_well_e * model.gain_dn_per_e + c, model.max_dn)), out=e
    )
    return e.astype(np.uint16).reshape(np.shape(mu))


def emva_noise(
    electrons: np.ndarray,
    model: VisualCameraModel,
    rng: np.random.Generator,
    *,
    exact_poisson_below_e: float = _EXACT_POISSON_BELOW_E,
) -> np.ndarray:
    """Draw the raw DN of one exposure from the mean electrons (EMVA 1288 linear model).

    Per pixel: collected charge ``n ~ Poisson(mu_e)`` (shot noise of signal and dark
    electrons), clipped at the full well; plus read noise ``N(0, read_noise_e^2)``; times the
    gain ``K``; plus the black level; rounded to integer DN and clipped to the ADC range
    ``[0, 2^adc_bits - 1]``. Hence, away from the clips, ``E[DN] = K mu_e + black`` and
    ``Var[DN] = K^2 (mu_e + read_noise_e^2) + 1/12``.

    Poisson draws are exact below ``exact_poisson_below_e`` electrons; above it shot and read
    noise are drawn together as one Gaussian ``N(mu_e, mu_e + read_noise_e^2)`` (exact mean and
    variance; see the module notes), and the full-well clip applies to that sum. Pass
    ``math.inf`` for exact Poisson everywhere (about eight times slower).

    The Gaussian draws use an inverse-CDF table of 2^16 normal quantiles fed by uniform 16-bit
    integers from ``rng`` (exact mean and variance, tails cut at 4.33 sigma), three times
    faster than ``Generator.standard_normal``.

    Args:
        electrons: mean electrons per pixel (:func:`expected_electrons`), >= 0, any shape.
        model: the camera.
        rng: the random generator (advanced by the draws).
        exact_poisson_below_e: the electron count under which shot noise is exact Poisson.

    Returns:
        uint16 DN, same shape.

    Raises:
        SensorError: for negative or non-finite electrons, or an ``rng`` that is not a
            ``numpy.random.Generator``.
    """
    m = _check_model(model)
    _check_rng(rng)
    mu = np.asarray(electrons, dtype=np.float32)
    if not np.all(np.isfinite(mu)) or (mu.size and float(mu.min()) < 0.0):
        raise SensorError("electrons: values must be finite and >= 0")
    below = float(exact_poisson_below_e)
    if math.isnan(below):
        raise SensorError("exact_poisson_below_e: must not be NaN")
    return _emva_noise(mu, m, rng, below)


def _check_rng(rng: object) -> np.random.Generator:
    if not isinstance(rng, np.random.Generator):
        raise SensorError(f"rng: need a numpy.random.Generator, got {type(rng)!r}")
    return rng


# ------------------------------------------------------------------------ output


@lru_cache(maxsize=2)
def _output_lut(tone: str) -> np.ndarray:
    """8-bit output codes of linear values ``i / 65535`` (the tone curve, or none)."""
    x = np.arange(65536, dtype=np.float64) / 65535.0
    if tone == "srgb":
        x = _srgb_encode(x)
    lut = np.rint(255.0 * x).astype(np.uint8)
    lut.setflags(write=False)
    return lut


@lru_cache(maxsize=16)
def _tone_lut(model: VisualCameraModel) -> np.ndarray:
    codes = np.arange(model.max_dn + 1, dtype=np.float64)
    x = np.clip((codes - model.black_level_dn) / (model.white_dn - model.black_level_dn), 0, 1)
    if model.tone == "srgb":
        x = _srgb_encode(x)
    lut = np.rint(255.0 * x).astype(np.uint8)
    lut.setflags(write=False)
    return lut


def tone_map(dn: np.ndarray, model: VisualCameraModel) -> np.ndarray:
    """Raw DN to the 8-bit output image.

    ``x = (DN - black_level_dn) / (white_dn - black_level_dn)`` clipped to [0, 1] with the
    model's **fixed** white level (:attr:`VisualCameraModel.white_dn`), then the sRGB curve
    (``tone="srgb"``) or none (``"linear"``), times 255, rounded.

    Args:
        dn: integer DN (:func:`emva_noise`), any shape; codes above the ADC range clip.
        model: the camera.

    Returns:
        uint8 image, same shape.

    Raises:
        SensorError: for a non-integer or negative-valued array type.
    """
    m = _check_model(model)
    d = np.asarray(dn)
    if not np.issubdtype(d.dtype, np.integer):
        raise SensorError(f"dn: need integer DN, got dtype {d.dtype}")
    if np.issubdtype(d.dtype, np.signedinteger) and d.size and int(d.min()) < 0:
        raise SensorError("dn: values must be >= 0")
    return np.take(_tone_lut(m), d, mode="clip")


def jpeg_roundtrip(rgb: np.ndarray, quality: int) -> np.ndarray:
    """Compress an RGB image to JPEG and decode it (``cv2.imencode`` / ``cv2.imdecode``).

    Args:
        rgb: (H, W, 3) uint8 RGB (converted to OpenCV's BGR order around the codec, so the
            codec's chroma subsampling meets the right channels).
        quality: JPEG quality, 1..100.

    Returns:
        (H, W, 3) uint8 RGB.

    Raises:
        SensorError: for a bad image or quality.
    """
    q = _integer("jpeg_quality", quality, 1, 100)
    img = _check_rgb8(rgb, "rgb")
    ok, buf = cv2.imencode(
        ".jpg", cv2.cvtColor(img, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, q]
    )
    if not ok:  # pragma: no cover - OpenCV's JPEG encoder does not fail on valid uint8 images
        raise SensorError("rgb: JPEG encoding failed")
    return cv2.cvtColor(cv2.imdecode(buf, cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)


def _check_rgb8(rgb: object, name: str, size: tuple[int, int] | None = None) -> np.ndarray:
    if not isinstance(rgb, np.ndarray):
        raise SensorError(f"{name}: need a numpy array, got {type(rgb)!r}")
    if rgb.dtype != np.uint8:
        raise SensorError(f"{name}: need dtype uint8, got {rgb.dtype}")
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        raise SensorError(f"{name}: need shape (H, W, 3), got {rgb.shape}")
    if size is not None and rgb.shape[:2] != size:
        raise SensorError(
            f"{name}: shape {rgb.shape} does not match the camera's {size[1]}x{size[0]} "
            f"(need ({size[0]}, {size[1]}, 3))"
        )
    return np.ascontiguousarray(rgb)


# ------------------------------------------------------------------------ the camera


class VisualCamera:
    """The visual camera chain around a rendered frame (a thin wrapper of this module's functions).

    ``capture_raw(rgb)`` is ``emva_noise(expected_electrons(lin, model,
    relative_illumination=vignetting_map(intrinsics, model.vignetting, k1=model.k1,
    k2=model.k2)), model, rng)`` with ``lin = apply_blur(distort(srgb_to_linear(rgb),
    intrinsics, model.k1, model.k2), model.blur_sigma_px)``, the maps computed once;
    ``capture`` adds :func:`tone_map` and the optional :func:`jpeg_roundtrip`. The output has
    the render's size and intrinsics (plus the model's distortion, see :meth:`undistort`).

    Args:
        model: the physical parameters.
        intrinsics: the camera's pinhole intrinsics; renders must have its size.
        rng: random generator of the noise (each capture draws from it).

    Raises:
        SensorError: for a wrong model, intrinsics or rng, or distortion that folds over.
    """

    def __init__(
        self,
        model: VisualCameraModel,
        intrinsics: CameraIntrinsics,
        rng: np.random.Generator,
        response: SpectralResponse = NIKON_D5100,
    ) -> None:
        self._model = _check_model(model)
        self._k = _check_intrinsics(intrinsics)
        self._rng = _check_rng(rng)
        m, k = self._model, self._k
        self._size = (k.height_px, k.width_px)
        self._distortion = distortion_maps(k, m.k1, m.k2) if m.distorted else None
        ri = vignetting_map(k, m.vignetting, k1=m.k1, k2=m.k2) if m.vignetting > 0.0 else None
        self._gain = _gain_map(m, ri, (*self._size, 3))
        self._ri = ri
        self.response = response
        rate = unit_photon_rate(response, m.f_number, m.pixel_pitch_um * 1e-6, m.lens_transmission)
        self._unit_e_per_s = (rate * m.quantum_efficiency).astype(np.float32)  # (3,)
        self._wb = (self._unit_e_per_s[1] / self._unit_e_per_s).astype(np.float32)
        self._ccm = np.asarray(response.colour_matrix, dtype=np.float32)
        self._exposure_s: float | None = None

    @property
    def model(self) -> VisualCameraModel:
        """The physical parameters."""
        return self._model

    @property
    def intrinsics(self) -> CameraIntrinsics:
        """The pinhole intrinsics (of both the render and the output; see the module notes)."""
        return self._k

    def _linear(self, rgb_render: np.ndarray) -> np.ndarray:
        img = _check_rgb8(rgb_render, "rgb_render", self._size)
        lin = cv2.LUT(img, _SRGB8_TO_LINEAR)
        if self._distortion is not None:
            lin = _remap(lin, self._distortion, False, cv2.BORDER_REPLICATE)
        if self._model.blur_sigma_px > 0.0:
            lin = apply_blur(lin, self._model.blur_sigma_px)
        return lin

    def expected_electrons(self, rgb_render: np.ndarray) -> np.ndarray:
        """The noise-free mean electrons per pixel of a render (before the full-well clip).

        Args:
            rgb_render: (H, W, 3) uint8 sRGB render of the camera's size.

        Returns:
            (H, W, 3) float32 electrons.
        """
        return _electrons(self._linear(rgb_render), self._gain, self._model.dark_electrons)

    def capture_raw(self, rgb_render: np.ndarray) -> np.ndarray:
        """The raw DN image of one exposure of a render (before tone mapping).

        Args:
            rgb_render: (H, W, 3) uint8 sRGB render (row 0 at the top) of the camera's size.

        Returns:
            (H, W, 3) uint16 DN in ``[0, 2^adc_bits - 1]``.

        Raises:
            SensorError: for a wrong size, shape or dtype (naming ``rgb_render``).
        """
        mu = self.expected_electrons(rgb_render)
        return _emva_noise(mu, self._model, self._rng, _EXACT_POISSON_BELOW_E)

    def capture(self, rgb_render: np.ndarray) -> np.ndarray:
        """The camera's 8-bit sRGB output image of a render.

        Args:
            rgb_render: (H, W, 3) uint8 sRGB render (row 0 at the top) of the camera's size.

        Returns:
            (H, W, 3) uint8 sRGB.

        Raises:
            SensorError: for a wrong size, shape or dtype (naming ``rgb_render``).
        """
        out = tone_map(self.capture_raw(rgb_render), self._model)
        if self._model.jpeg_quality is not None:
            out = jpeg_roundtrip(out, self._model.jpeg_quality)
        return out

    def undistort(self, image: np.ndarray, *, nearest: bool = False) -> np.ndarray:
        """:func:`undistort_image` with this camera's intrinsics and distortion (a copy if none).

        Args:
            image: (H, W) or (H, W, C) image or mask of the camera's size.
            nearest: nearest-neighbour sampling (for masks and labels).

        Returns:
            the image in the ideal pinhole geometry the fuser assumes.
        """
        return undistort_image(image, self._k, self._model.k1, self._model.k2, nearest=nearest)

    # ------------------------------------------------------------------ radiance path
    @property
    def exposure_s(self) -> float | None:
        """The exposure the next radiance capture will use (None before the first)."""
        return self._exposure_s

    def reset_exposure(self) -> None:
        """Forget the auto-exposure state (the next capture meters itself)."""
        self._exposure_s = None

    def capture_radiance(
        self, radiance: np.ndarray, *, angular_rate_rad_s: np.ndarray | None = None
    ) -> RadianceCapture:
        """The camera's image of an HDR radiance frame (:mod:`scenes.radiance`'s unit).

        Optics (distortion, veiling glare, the Gaussian PSF, motion blur over the exposure,
        vignetting), then the sensor: electrons from the camera equation
        (:func:`sensors.exposure.unit_photon_rate`, the quantum efficiency, the exposure
        time), EMVA 1288 noise and the full-well and ADC clips on the sensor's own
        (unbalanced) channels; then the camera's processing: white balance, the colour matrix,
        the fixed white level and the tone curve. Auto-exposure meters each frame for the
        next (the first frame meters itself).

        Args:
            radiance: (H, W, 3) float32 raw radiance (>= 0) of the camera's size.
            angular_rate_rad_s: (3,) the camera's angular velocity in its own axes (x right,
                y down, z forward), rad/s; None: still.

        Returns:
            the capture.

        Raises:
            SensorError: for a wrong size, shape or non-finite / negative radiance.
        """
        m = self._model
        lin = np.asarray(radiance, dtype=np.float32)
        if lin.shape != (*self._size, 3):
            raise SensorError(
                f"radiance: shape {lin.shape} does not match the camera's "
                f"({self._size[0]}, {self._size[1]}, 3)"
            )
        if not np.all(np.isfinite(lin)) or float(lin.min(initial=0.0)) < 0.0:
            raise SensorError("radiance: values must be finite and >= 0")
        metered = metered_luminance(lin, m.exposure, colour_matrix=self._ccm)
        if self._exposure_s is None:
            self._exposure_s = next_exposure_s(
                metered, float(self._unit_e_per_s[1]), m.full_well_e, m.exposure
            )
        t = self._exposure_s
        if self._distortion is not None:
            lin = _remap(lin, self._distortion, False, cv2.BORDER_REPLICATE)
        if m.glare_fraction > 0.0:
            lin = apply_glare(lin, m.glare_fraction, m.glare_r0_px)
        if m.blur_sigma_px > 0.0:
            lin = apply_blur(lin, m.blur_sigma_px)
        if angular_rate_rad_s is not None:
            w = np.asarray(angular_rate_rad_s, dtype=np.float64)
            # turning about y moves the image along x, about x along y (pinhole, small angles)
            lin = motion_blur(lin, self._k.fx_px * w[1] * t, -self._k.fy_px * w[0] * t)
        scale = self._unit_e_per_s * np.float32(t)
        mu = lin * scale
        if self._ri is not None:
            mu *= self._ri[..., None]
        mu += np.float32(m.dark_electrons)
        dn = _emva_noise(mu, m, self._rng, _EXACT_POISSON_BELOW_E)
        # white balance and the colour matrix in one 3 x 3 transform, on the fixed white level
        scale = np.float32(1.0 / (m.white_dn - m.black_level_dn))
        matrix = (self._ccm * self._wb[None, :] * scale).astype(np.float32)
        offset = -(matrix @ np.full(3, m.black_level_dn, np.float32))
        lin = cv2.transform(dn.astype(np.float32), np.hstack([matrix, offset[:, None]]))
        # the tone curve through a 16-bit table (an output code moves by at most 1, rarely)
        codes = np.empty(lin.shape, np.uint16)
        np.multiply(np.clip(lin, 0.0, 1.0, out=lin), 65535.0, out=lin)
        np.rint(lin, out=lin)
        codes[:] = lin
        image = np.take(_output_lut(m.tone), codes)
        if m.jpeg_quality is not None:
            image = jpeg_roundtrip(image, m.jpeg_quality)
        self._exposure_s = next_exposure_s(
            metered, float(self._unit_e_per_s[1]), m.full_well_e, m.exposure
        )
        return RadianceCapture(image=image, raw_dn=dn, exposure_s=t)


@dataclass(frozen=True, eq=False)
class RadianceCapture:
    """One capture of a radiance frame.

    Attributes:
        image: (H, W, 3) uint8 sRGB output.
        raw_dn: (H, W, 3) uint16 sensor DN (before white balance and colour correction).
        exposure_s: the exposure time used, seconds.
    """

    image: np.ndarray
    raw_dn: np.ndarray
    exposure_s: float
