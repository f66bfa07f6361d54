"""Fire dynamics: flicker spectrum and moments, spread rates and determinism, footprints."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from scenes.fire_dynamics import (
    CellularFireSpread,
    FireDynamicsError,
    FireState,
    FlickerProcess,
    disk_footprint,
    puffing_frequency_hz,
    rasterise_footprint,
)
from scenes.terrain import Terrain

# ----------------------------------------------------------------------------- flicker

_N_SAMPLES = 2**17  # about 36 min at 60 Hz
_SEGMENT = 4096  # Welch segment: 68 s, bins of 0.0146 Hz (<= 2 % of the lowest peak tested)


def _series(flicker: FlickerProcess, output: str = "height") -> np.ndarray:
    return flicker.values(np.arange(_N_SAMPLES) * flicker.dt_s, output=output)


def _welch(x: np.ndarray, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
    window = np.hanning(_SEGMENT)
    x = x - x.mean()
    starts = range(0, x.size - _SEGMENT + 1, _SEGMENT // 2)
    psd = np.mean([np.abs(np.fft.rfft(x[s : s + _SEGMENT] * window)) ** 2 for s in starts], 0)
    return np.fft.rfftfreq(_SEGMENT, dt_s), psd


@pytest.mark.parametrize("diameter_m", [0.5, 1.0, 4.0])
def test_flicker_spectrum_peaks_at_the_puffing_frequency(diameter_m):
    """Welch peak within 15 % of 1.5 / sqrt(D) for both outputs, and a clear peak.

    Tolerance: with Q = 4 the resonance's half-power half-width is f / (2 Q) = 12.5 % of f;
    63 half-overlapping Hann segments put the scatter of the averaged PSD at about 10 %, so
    the argmax falls where the spectrum is >= 0.8 of its peak, within about 6 % of f; the bins
    add <= 1 %. 15 % leaves a wide margin (and the seed is fixed).
    """
    f0 = 1.5 / math.sqrt(diameter_m)
    assert puffing_frequency_hz(diameter_m) == pytest.approx(f0)
    flicker = FlickerProcess(diameter_m, np.random.default_rng(11))
    assert flicker.frequency_hz == pytest.approx(f0)
    for output in ("height", "brightness"):
        freq, psd = _welch(_series(flicker, output), flicker.dt_s)
        peak = freq[np.argmax(psd)]
        assert abs(peak - f0) <= 0.15 * f0, (output, peak, f0)
        low = psd[(freq > 0.0) & (freq < 0.2 * f0)].mean()
        high = psd[(freq > 2.5 * f0) & (freq < 3.5 * f0)].mean()
        assert psd.max() > 5.0 * low and psd.max() > 5.0 * high


@pytest.mark.parametrize("relative_std", [0.1, 0.25, 0.5])
def test_flicker_mean_is_one_and_std_is_the_relative_std(relative_std):
    """Batch means (32 batches of 68 s, each many correlation times) give the standard errors.

    |mean - 1| and |std - relative_std| must lie within 4 standard errors (two-sided
    p ~ 6e-5 under normality); the errors themselves are small, so the check has teeth.
    """
    flicker = FlickerProcess(1.0, np.random.default_rng(5), relative_std=relative_std)
    for output in ("height", "brightness"):
        batches = _series(flicker, output).reshape(32, -1)
        means, stds = batches.mean(axis=1), batches.std(axis=1)
        se_mean = means.std(ddof=1) / math.sqrt(32)
        se_std = stds.std(ddof=1) / math.sqrt(32)
        assert se_mean < 0.02 * relative_std + 1e-3 and se_std < 0.02 * relative_std + 1e-3
        assert abs(means.mean() - 1.0) < 4.0 * se_mean
        # + 1 %: a 68 s batch's std is biased low by its own mean's scatter (~0.2 %)
        assert abs(stds.mean() - relative_std) < 4.0 * se_std + 0.01 * relative_std
        assert batches.min() >= 0.2


def test_brightness_is_strongly_but_not_perfectly_correlated_with_height():
    flicker = FlickerProcess(2.0, np.random.default_rng(8), brightness_correlation=0.9)
    rho = np.corrcoef(_series(flicker), _series(flicker, "brightness"))[0, 1]
    assert 0.85 < rho < 0.95  # design value ~0.9; 1e5 samples: standard error << 0.01
    same = FlickerProcess(2.0, np.random.default_rng(8), brightness_correlation=1.0)
    t = np.arange(200) * 0.05
    assert np.array_equal(same.values(t), same.values(t, output="brightness"))


def test_flicker_is_deterministic_and_independent_of_query_order():
    times = np.random.default_rng(0).uniform(0.0, 300.0, 500)
    a = FlickerProcess(1.0, np.random.default_rng(3))
    forward = a.values(np.sort(times))
    b_rng = np.random.default_rng(3)
    b = FlickerProcess(1.0, b_rng)
    b_rng.random(1000)  # the caller's later use of its stream changes nothing
    assert b.value(float(times.max())) == forward[-1]  # the farthest first
    order = np.argsort(np.sort(times))[::-1]
    backward = np.array([b.value(float(t)) for t in np.sort(times)[order]])
    assert np.array_equal(backward, forward[order])
    c = FlickerProcess(1.0, np.random.default_rng(4))
    assert not np.allclose(c.values(np.sort(times)), forward)
    assert b.brightness(12.5) == b.value(12.5, output="brightness")


def test_flicker_interpolates_linearly_and_degenerates_to_one():
    flicker = FlickerProcess(1.0, np.random.default_rng(9), dt_s=0.02)
    knots = flicker.values(np.array([1.00, 1.02]))
    assert flicker.value(1.005) == pytest.approx(0.75 * knots[0] + 0.25 * knots[1], rel=1e-12)
    assert flicker.values(np.zeros((3, 4))).shape == (3, 4)
    still = FlickerProcess(1.0, np.random.default_rng(9), relative_std=0.0)
    assert np.array_equal(still.values(np.linspace(0, 50, 101)), np.ones(101))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"diameter_m": 0.0}, "diameter_m"),
        ({"diameter_m": -1.0}, "diameter_m"),
        ({"diameter_m": 0.005}, "diameter_m"),  # 21 Hz: under 4 steps a period at 60 Hz
        ({"relative_std": 0.7}, "relative_std"),
        ({"relative_std": -0.1}, "relative_std"),
        ({"dt_s": 0.0}, "dt_s"),
        ({"quality_factor": 0.5}, "quality_factor"),
        ({"brightness_correlation": 1.5}, "brightness_correlation"),
        ({"rng": 3}, "rng"),
    ],
)
def test_flicker_rejects_bad_arguments(kwargs, match):
    args = {"diameter_m": 1.0, "rng": np.random.default_rng(0)} | kwargs
    diameter, rng = args.pop("diameter_m"), args.pop("rng")
    with pytest.raises(FireDynamicsError, match=match):
        FlickerProcess(diameter, rng, **args)


def test_flicker_rejects_bad_queries():
    flicker = FlickerProcess(1.0, np.random.default_rng(0))
    with pytest.raises(FireDynamicsError, match=r"times_s.*-1"):
        flicker.value(-1.0)
    with pytest.raises(FireDynamicsError, match="times_s"):
        flicker.values(np.array([0.0, np.nan]))
    with pytest.raises(FireDynamicsError, match=r"output.*colour"):
        flicker.value(1.0, output="colour")  # type: ignore[arg-type]


# ----------------------------------------------------------------------------- spread


def _flat(n: int, res: float = 1.0, origin=(0.0, 0.0)) -> Terrain:
    return Terrain(np.zeros((n, n)), res, origin)


def _radius(mask: np.ndarray, cell_m: float = 1.0) -> float:
    return math.sqrt(mask.sum() * cell_m * cell_m / math.pi)


def test_spread_radius_grows_at_the_base_rate_on_flat_uniform_fuel():
    """Equivalent radius of the burnt area vs time: slope within 6 % of the base rate.

    Calibrated on radii of 50-175 cells (mean 1.00 x base, seed SD 0.3 %); here radii of
    15-60 cells, where front curvature and the ignition disk still matter by a few percent,
    hence 6 % per seed and 4 % for the mean over 4 seeds. The 8-neighbour lattice leaves the
    diagonals a few percent ahead of the axes: checked within 10 %.
    """
    base = 0.05
    n = 141
    times = np.linspace(300.0, 1200.0, 7)
    slopes = []
    for seed in range(4):
        fire = CellularFireSpread(
            _flat(n), np.random.default_rng(seed), base_rate_m_s=base, residence_s=120.0
        )
        fire.ignite((70.5, 70.5), 2.0, 0.0)
        radii = [_radius(fire.ignited(t)) for t in times]
        slopes.append(np.polyfit(times, radii, 1)[0])
        burnt = fire.ignited(times[-1])
        axis = np.mean([burnt[70, 70:].sum(), burnt[70, :71].sum(), burnt[70:, 70].sum()])
        diagonal = math.sqrt(2.0) * np.diagonal(burnt)[70:].sum()
        assert 0.9 < diagonal / axis < 1.15
    slopes = np.array(slopes) / base
    assert np.all(np.abs(slopes - 1.0) < 0.06), slopes
    assert abs(slopes.mean() - 1.0) < 0.04, slopes


def test_a_slow_fuel_keeps_burning_and_spreads_at_its_own_rate():
    """Fuel factor 0.3: the front creeps at 0.3 x base instead of going out (class docstring).

    With one residence for every fuel, ``1.5 d / ROS`` = 100 s here against 60 s, and the
    fire died within minutes (a numerical extinction). Each cell now burns ``60 / 0.3`` s; the
    equivalent radius of the burnt area grows at 0.3 x base within the 6 % per seed and 4 %
    in the mean of the uniform-fuel test (radii of 12-45 cells).
    """
    base, f = 0.05, 0.3
    times = np.linspace(800.0, 3000.0, 7)
    slopes = []
    for seed in range(4):
        fire = CellularFireSpread(
            _flat(121),
            np.random.default_rng(seed),
            base_rate_m_s=base,
            residence_s=60.0,
            fuel_factor=np.full((121, 121), f),
        )
        assert np.all(fire.cell_residence_s == pytest.approx(60.0 / f))
        fire.ignite((60.5, 60.5), 2.0, 0.0)
        radii = [_radius(fire.ignited(t)) for t in times]
        slopes.append(np.polyfit(times, radii, 1)[0])
        assert fire.burning(times[-1]).sum() > 100  # a ring still burns at the end
        age = times[-1] - fire.ignition_time_s[fire.burning(times[-1])]
        assert age.max() < 60.0 / f and age.max() > 60.0  # held longer than a grass cell
    slopes = np.array(slopes) / (f * base)
    assert np.all(np.abs(slopes - 1.0) < 0.06), slopes
    assert abs(slopes.mean() - 1.0) < 0.04, slopes


def test_a_grass_front_goes_on_into_litter_at_the_litter_rate():
    """Grass (factor 1) west of x = 40 m, litter (0.3) east of it; a fire lit in the grass.

    A link runs at its target's rate and must catch while its source burns, so with each
    cell holding its own fuel's residence the grass front all but stopped at the edge (most
    grass-to-litter links outlived the grass cell). The litter front must start within two
    mean link delays (2 x 1.326 d / ROS = 177 s) of the edge's ignition and then advance at
    0.3 x base: the burnt depth into the litter grows at that rate within 8 % per seed.
    """
    ny, nx, base, f = 60, 160, 0.05, 0.3
    fuel = np.where(np.arange(nx)[None, :] < 40, 1.0, f) * np.ones((ny, 1))
    times = np.array([1500.0, 2500.0, 3500.0, 4500.0])
    for seed in range(3):
        fire = CellularFireSpread(
            Terrain(np.zeros((ny, nx)), 1.0),
            np.random.default_rng(seed),
            base_rate_m_s=base,
            residence_s=60.0,
            fuel_factor=fuel,
        )
        fire.ignite((10.5, 30.5), 2.0, 0.0)
        rows = slice(25, 36)  # about the ignition's row: the front meets the edge head-on
        depth = [fire.ignited(t)[rows, 40:].sum(axis=1).mean() for t in times]
        t_edge = fire.ignition_time_s[rows, 39]
        t_litter = fire.ignition_time_s[rows, 40]
        assert np.all(np.isfinite(t_litter))
        assert float(np.median(t_litter - t_edge)) < 2 * 1.326 / (f * base)
        rate = np.polyfit(times, depth, 1)[0]
        assert abs(rate / (f * base) - 1.0) < 0.08, rate


def test_a_cell_burns_as_long_as_its_slowest_neighbour_needs():
    fuel = np.where(np.arange(40)[None, :] < 20, 1.5, 0.5) * np.ones((40, 1))
    fuel[:, 30] = 0.0  # a road: no fuel, so no say in its neighbours' residence
    fire = CellularFireSpread(
        _flat(40), np.random.default_rng(0), residence_s=60.0, fuel_factor=fuel
    )
    stay = fire.cell_residence_s
    assert np.all(stay[:, :19] == 60.0)  # factor >= 1 all about: the reference residence
    assert np.all(stay[:, 19:] == 120.0)  # column 19 borders the 0.5 fuel


def test_wind_pushes_the_fire_downwind():
    n = 161
    fire = CellularFireSpread(
        _flat(n), np.random.default_rng(1), wind_m_s=(4.0, 0.0), base_rate_m_s=0.05
    )
    fire.ignite((60.5, 80.5), 2.0, 0.0)
    burnt = fire.ignited(600.0)
    cols = np.flatnonzero(burnt.any(axis=0))
    downwind, upwind = cols.max() + 0.5 - 60.5, 60.5 - (cols.min() + 0.5)
    # exp(0.1 * 4) = 1.49 downwind vs 0.67 upwind: expect ~2.2 x
    assert downwind > 1.6 * upwind, (downwind, upwind)
    rows = np.flatnonzero(burnt.any(axis=1))
    across = 0.5 * (rows.max() - rows.min() + 1)
    assert upwind < across < downwind


def test_a_fuel_break_stops_the_fire_and_rock_never_burns():
    n = 120
    fuel = np.ones((n, n))
    fuel[:, 80:82] = 0.0  # 2 m road, north-south
    fire = CellularFireSpread(
        _flat(n), np.random.default_rng(2), fuel_factor=fuel, base_rate_m_s=0.05
    )
    fire.ignite((40.5, 60.5), 3.0, 0.0)
    fire.advance_to(5000.0)  # long past burn-out
    burnt = fire.ignited(5000.0)
    assert burnt[:, :80].mean() > 0.99  # it reached the road everywhere
    assert not burnt[:, 80:].any()
    assert not fire.burning(5000.0).any() and np.array_equal(fire.burnt(5000.0), burnt)


def test_upslope_runs_faster_than_downslope():
    n = 161
    slope = math.tan(math.radians(15.0))
    y = (np.arange(n) + 0.5)[:, None] * np.ones((1, n))
    terrain = Terrain(slope * y, 1.0)  # rising northward
    fire = CellularFireSpread(terrain, np.random.default_rng(4), base_rate_m_s=0.05)
    fire.ignite((80.5, 60.5), 2.0, 0.0)
    rows = np.flatnonzero(fire.ignited(500.0).any(axis=1))
    up, down = rows.max() + 0.5 - 60.5, 60.5 - (rows.min() + 0.5)
    # exp(0.069 * 15) = 2.8 up vs 0.36 down
    assert up > 2.5 * down, (up, down)


def test_spread_is_deterministic_per_seed_whatever_the_call_pattern():
    def fresh(seed=7, **kwargs):
        return CellularFireSpread(
            _flat(90), np.random.default_rng(seed), base_rate_m_s=0.05, **kwargs
        )

    a = fresh()
    a.ignite((30.0, 30.0), 2.0, 0.0)
    a.ignite((60.0, 55.0), 1.0, 100.0)
    a.advance_to(700.0)
    b = fresh(internal_step_s=0.37)
    b.ignite((60.0, 55.0), 1.0, 100.0)  # other order
    steps = np.random.default_rng(0).uniform(0.0, 40.0, 200)
    for dt in steps:
        b.step(float(dt))
        if b.time_s > 50.0 and not b.ignited(0.0).any():
            b.ignite((30.0, 30.0), 2.0, 0.0)  # added after its time: recomputed exactly
        if b.time_s >= 700.0:
            break
    b.advance_to(700.0)
    ta = np.where(a.ignition_time_s <= 700.0, a.ignition_time_s, np.inf)
    tb = np.where(b.ignition_time_s <= 700.0, b.ignition_time_s, np.inf)
    assert np.isfinite(ta).sum() > 500
    assert np.array_equal(ta, tb)
    c = fresh(seed=8)
    c.ignite((30.0, 30.0), 2.0, 0.0)
    c.ignite((60.0, 55.0), 1.0, 100.0)
    assert not np.array_equal(c.ignited(700.0), a.ignited(700.0))


def test_state_masks_centre_and_footprint_are_consistent():
    fire = CellularFireSpread(
        _flat(100, 0.5, (-20.0, 10.0)),
        np.random.default_rng(3),
        cell_m=1.0,
        base_rate_m_s=0.04,
        residence_s=80.0,
    )
    assert fire.shape == (50, 50) and fire.origin_m == (-20.0, 10.0)
    offsets = np.arange(-3.5, 4.0)  # cell centres about the corner (5, 35)
    inside = int((np.hypot(*np.meshgrid(offsets, offsets)) <= 3.0).sum())
    assert inside == 32 and fire.ignite((5.0, 35.0), 3.0, 10.0) == inside
    t = 400.0
    ign, burning, burnt = fire.ignited(t), fire.burning(t), fire.burnt(t)
    assert np.array_equal(burning, ign & ~burnt) and burning.any() and burnt.any()
    age = t - fire.ignition_time_s[burning]
    assert np.all((age >= 0.0) & (age < 80.0))
    xy = fire.burning_cells_xy(t)
    assert xy.shape == (burning.sum(), 2)
    state = fire.state(t)
    assert state.burning_area_m2 == pytest.approx(burning.sum())
    assert state.burnt_area_m2 == pytest.approx(ign.sum())
    assert state.equivalent_diameter_m == pytest.approx(math.sqrt(4 * burning.sum() / math.pi))
    assert np.allclose(state.centre_xy_m, xy.mean(axis=0))
    assert np.hypot(*(state.centre_xy_m - (5.0, 35.0))) < 3.0  # no wind: ring about the start
    assert fire.state(t + 100.0).burnt_area_m2 > state.burnt_area_m2
    assert np.isnan(fire.state(0.0).centre_xy_m).all() and fire.state(0.0).n_burning == 0
    grid = SimpleNamespace(origin_m=(-23.3, 7.1), resolution_m=2.7, shape=(30, 30))
    frac = fire.footprint(t, grid)
    assert frac.dtype == np.float32 and frac.shape == (30, 30)
    assert float(frac.sum(dtype=np.float64)) * 2.7**2 == pytest.approx(burning.sum(), rel=1e-6)


def test_fuel_callable_equals_fuel_array():
    def fuel_at(xy):
        return np.where(xy[..., 0] > 40.0, 0.0, 1.0 + 0.01 * xy[..., 1])

    terrain = _flat(60)
    centres = np.stack(np.meshgrid(np.arange(60) + 0.5, np.arange(60) + 0.5), axis=-1)
    a = CellularFireSpread(terrain, np.random.default_rng(1), fuel_factor=fuel_at)
    b = CellularFireSpread(terrain, np.random.default_rng(1), fuel_factor=fuel_at(centres))
    for fire in (a, b):
        fire.ignite((20.0, 20.0), 2.0, 0.0)
    assert np.array_equal(a.ignition_time_s, b.ignition_time_s)
    assert np.array_equal(a.ignited(2000.0), b.ignited(2000.0))
    assert not a.ignited(1e4)[:, 41:].any()


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"base_rate_m_s": -0.01}, r"base_rate_m_s.*-0\.01"),
        ({"base_rate_m_s": 0.0}, "base_rate_m_s"),
        ({"residence_s": 0.0}, "residence_s"),
        ({"cell_m": 0.0}, "cell_m"),
        ({"cell_m": 100.0}, "cell_m.*100"),
        ({"wind_m_s": (1.0, 2.0, 3.0)}, "wind_m_s"),
        ({"wind_coefficient_s_m": -0.1}, "wind_coefficient_s_m"),
        ({"fuel_factor": np.ones((20, 21))}, r"fuel_factor.*\(20, 21\)"),
        ({"fuel_factor": -np.ones((20, 20))}, "fuel_factor"),
        ({"fuel_factor": np.full((20, 20), np.nan)}, "fuel_factor"),
        ({"fuel_factor": lambda xy: np.ones(3)}, r"fuel_factor\(xy_m\).*\(3,\)"),
        ({"internal_step_s": -1.0}, "internal_step_s"),
    ],
)
def test_spread_rejects_bad_arguments(kwargs, match):
    with pytest.raises(FireDynamicsError, match=match):
        CellularFireSpread(_flat(20), np.random.default_rng(0), **kwargs)


def test_spread_rejects_bad_ignitions_and_times():
    fuel = np.ones((20, 20))
    fuel[:, :5] = 0.0
    fire = CellularFireSpread(_flat(20), np.random.default_rng(0), fuel_factor=fuel)
    with pytest.raises(FireDynamicsError, match=r"ignite\.xy_m.*25\.0"):
        fire.ignite((25.0, 5.0), 1.0, 0.0)
    with pytest.raises(FireDynamicsError, match=r"ignite\.xy_m.*-0\.1"):
        fire.ignite((-0.1, 5.0), 1.0, 0.0)
    with pytest.raises(FireDynamicsError, match="no flammable cell"):
        fire.ignite((2.0, 5.0), 1.0, 0.0)
    with pytest.raises(FireDynamicsError, match="radius_m"):
        fire.ignite((10.0, 5.0), -1.0, 0.0)
    with pytest.raises(FireDynamicsError, match="time_s"):
        fire.ignite((10.0, 5.0), 1.0, math.inf)
    with pytest.raises(FireDynamicsError, match="dt_s"):
        fire.step(-1.0)
    with pytest.raises(FireDynamicsError, match="rng"):
        CellularFireSpread(_flat(20), 0)  # type: ignore[arg-type]
    assert fire.ignite((10.2, 5.2), 0.1, 0.0) == 1  # no centre in the disk: its own cell
    assert fire.ignited(0.0)[5, 10]


# ----------------------------------------------------------------------------- footprints


def _random_blob(shape, seed):
    rng = np.random.default_rng(seed)
    return rng.random(shape) < 0.3


@pytest.mark.parametrize(
    ("target_res", "target_origin"),
    [(1.0, (3.3, -2.1)), (0.7, (2.95, -2.4)), (2.5, (1.0, -5.0)), (3.3, (-0.4, -3.9))],
)
def test_rasterised_area_is_conserved(target_res, target_origin):
    mask = _random_blob((37, 53), 1)
    src_org, src_res = (3.3, -2.1), 1.0
    shape = (
        math.ceil((37 + 3) / target_res) + 2,
        math.ceil((53 + 3) / target_res) + 2,
    )
    frac = rasterise_footprint(mask, src_org, src_res, target_origin, target_res, shape)
    assert frac.dtype == np.float32 and frac.shape == shape
    assert frac.min() >= 0.0 and frac.max() <= 1.0
    area = float(frac.sum(dtype=np.float64)) * target_res**2
    assert area == pytest.approx(mask.sum() * src_res**2, rel=1e-6)
    cells = np.argwhere(mask)
    again = rasterise_footprint(
        np.concatenate([cells, cells[:5]]), src_org, src_res, target_origin, target_res, shape
    )
    assert np.allclose(again, frac, atol=1e-6)


def test_rasterise_exact_values():
    mask = np.zeros((4, 4), bool)
    mask[1, 1] = True
    same = rasterise_footprint(mask, (0, 0), 1.0, (0, 0), 1.0, (4, 4))
    assert np.array_equal(same, mask.astype(np.float32))
    half = rasterise_footprint(mask, (0, 0), 1.0, (0.5, 0.0), 1.0, (4, 4))
    assert half[1, 0] == pytest.approx(0.5) and half[1, 1] == pytest.approx(0.5)
    coarse = rasterise_footprint(mask, (0, 0), 1.0, (0, 0), 2.0, (2, 2))
    assert coarse[0, 0] == pytest.approx(0.25) and coarse.sum() == pytest.approx(0.25)
    weights = np.full((2, 2), 0.5)
    assert rasterise_footprint(weights, (0, 0), 1.0, (0, 0), 2.0, (1, 1))[0, 0] == 0.5
    off = rasterise_footprint(mask, (0, 0), 1.0, (1.5, 0.0), 1.0, (4, 4))  # half off the grid
    assert off.sum() == pytest.approx(0.5)
    empty = np.zeros((0, 2), np.int64)
    assert not rasterise_footprint(empty, (0, 0), 1.0, (0, 0), 1.0, (3, 3)).any()
    assert not rasterise_footprint(mask, (0, 0), 1.0, (50, 50), 1.0, (3, 3)).any()


def test_rasterise_rejects_bad_inputs():
    with pytest.raises(FireDynamicsError, match="burning_mask_or_cells"):
        rasterise_footprint(np.zeros((3, 3), np.int32), (0, 0), 1.0, (0, 0), 1.0, (3, 3))
    with pytest.raises(FireDynamicsError, match="burning_mask_or_cells"):
        rasterise_footprint(np.full((3, 3), 1.5), (0, 0), 1.0, (0, 0), 1.0, (3, 3))
    with pytest.raises(FireDynamicsError, match=r"source_resolution_m.*-1"):
        rasterise_footprint(np.ones((3, 3), bool), (0, 0), -1.0, (0, 0), 1.0, (3, 3))
    with pytest.raises(FireDynamicsError, match="target_shape"):
        rasterise_footprint(np.ones((3, 3), bool), (0, 0), 1.0, (0, 0), 1.0, (3, 0))
    with pytest.raises(FireDynamicsError, match="target_origin_m"):
        rasterise_footprint(np.ones((3, 3), bool), (0, 0), 1.0, (0, np.nan), 1.0, (3, 3))


@pytest.mark.parametrize(
    ("centre", "diameter", "res"),
    [((20.0, 20.0), 1.0, 1.0), ((20.3, 19.1), 7.3, 1.0), ((21.0, 18.0), 12.0, 2.3)],
)
def test_disk_area_is_within_the_supersampling_bound(centre, diameter, res):
    s = 8
    frac = disk_footprint(centre, diameter, (0.0, 0.0), res, (40, 40), supersample=s)
    assert frac.dtype == np.float32 and frac.min() >= 0.0 and frac.max() <= 1.0
    h = res / s
    area = float(frac.sum(dtype=np.float64)) * res * res
    assert abs(area - math.pi * diameter**2 / 4) <= h * (4 * diameter + 8 * h)
    rows, cols = np.nonzero(frac)
    xc, yc = (cols + 0.5) * res, (rows + 0.5) * res
    assert np.all(np.hypot(xc - centre[0], yc - centre[1]) <= diameter / 2 + res)
    deep = np.hypot(xc - centre[0], yc - centre[1]) < diameter / 2 - res
    assert np.all(frac[rows[deep], cols[deep]] == 1.0)


def test_disk_clipped_by_the_grid_and_degenerate_cases():
    full = disk_footprint((0.0, 0.0), 10.0, (-10.0, -10.0), 1.0, (20, 20))
    quarter = disk_footprint((0.0, 0.0), 10.0, (0.0, 0.0), 1.0, (20, 20))
    assert quarter.sum() == pytest.approx(full.sum() / 4, rel=1e-6)
    assert not disk_footprint((5.0, 5.0), 0.0, (0, 0), 1.0, (10, 10)).any()
    assert not disk_footprint((50.0, 5.0), 4.0, (0, 0), 1.0, (10, 10)).any()
    with pytest.raises(FireDynamicsError, match="supersample"):
        disk_footprint((5.0, 5.0), 1.0, (0, 0), 1.0, (10, 10), supersample=0)
    with pytest.raises(FireDynamicsError, match="diameter_m"):
        disk_footprint((5.0, 5.0), -1.0, (0, 0), 1.0, (10, 10))


def test_fire_state_from_a_fractional_mask():
    w = np.zeros((10, 10))
    w[2, 3], w[2, 5] = 1.0, 0.5
    state = FireState.from_mask(w, (100.0, 200.0), 2.0, time_s=5.0)
    assert state.burning_area_m2 == pytest.approx(6.0)
    assert state.centre_xy_m[0] == pytest.approx(100.0 + 2.0 * (3.5 + 0.5 * 5.5) / 1.5)
    assert state.centre_xy_m[1] == pytest.approx(205.0)
    assert state.equivalent_diameter_m == pytest.approx(math.sqrt(24.0 / math.pi))
    assert state.n_burning == 2
    with pytest.raises(FireDynamicsError, match="ignited_mask"):
        FireState.from_mask(w, (0.0, 0.0), 1.0, ignited_mask=np.ones((3, 3)))
