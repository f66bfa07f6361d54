"""Alarms (eq. 16) and their tracking."""

import numpy as np
import pytest

from fusion import (
    AlarmConfig,
    AlarmStatus,
    AlarmTracker,
    FireGrid,
    FusionInputError,
    GridConfig,
    GridGeometry,
    extract_alarms,
    logit,
)


def sloped_geometry(shape=(60, 80), gx=0.3, gy=-0.1):
    geo0 = GridGeometry.flat((10.0, 20.0), 0.5, shape)
    xy = geo0.cell_xy()
    return GridGeometry((10.0, 20.0), 0.5, 100.0 + gx * xy[..., 0] + gy * xy[..., 1])


def test_uniform_rectangle_has_analytic_centroid_and_covariance():
    geo = sloped_geometry()
    l = np.full(geo.shape, np.float32(logit(0.01)))
    r0, r1, c0, c1 = 10, 21, 30, 47  # 11 x 17 cells at p = 0.8
    l[r0:r1, c0:c1] = np.float32(logit(0.8))
    (alarm,) = extract_alarms(l, None, 0.5, geo)
    res = 0.5
    mx = 10.0 + (0.5 * (c0 + c1 - 1) + 0.5) * res
    my = 20.0 + (0.5 * (r0 + r1 - 1) + 0.5) * res
    np.testing.assert_allclose(alarm.mean_m, [mx, my, 100.0 + 0.3 * mx - 0.1 * my], atol=1e-9)
    vx = ((c1 - c0) ** 2 - 1) / 12.0 * res**2  # discrete uniform variance
    vy = ((r1 - r0) ** 2 - 1) / 12.0 * res**2
    expect = np.array(
        [[vx, 0.0, 0.3 * vx], [0.0, vy, -0.1 * vy], [0.3 * vx, -0.1 * vy, 0.09 * vx + 0.01 * vy]]
    )
    np.testing.assert_allclose(alarm.covariance_m2, expect, atol=1e-9)
    assert alarm.n_cells == 11 * 17
    assert alarm.mass == pytest.approx(0.8 * 187, rel=1e-6)
    assert alarm.peak == pytest.approx(0.8, rel=1e-6)


def test_gaussian_blob_has_its_centroid_and_covariance():
    geo = GridGeometry.flat((0.0, 0.0), 1.0, (200, 200))
    xy = geo.cell_xy()
    mu = np.array([101.3, 87.6])
    cov = np.array([[90.0, 30.0], [30.0, 50.0]])
    d = xy - mu
    q = np.einsum("...i,ij,...j->...", d, np.linalg.inv(cov), d)
    p = 0.98 * np.exp(-0.5 * q)
    l = np.float32(logit(np.clip(p, 1e-30, None)))
    # threshold far in the tail (6 sigma) so truncation is negligible
    (alarm,) = extract_alarms(l, None, 0.98 * np.exp(-18.0), geo)
    np.testing.assert_allclose(alarm.mean_m[:2], mu, atol=1e-3)
    np.testing.assert_allclose(alarm.covariance_m2[:2, :2], cov, rtol=2e-3)


def test_eight_connectivity_and_ordering():
    geo = GridGeometry.flat((0.0, 0.0), 1.0, (10, 10))
    l = np.full(geo.shape, -5.0, np.float32)
    l[2, 2] = l[3, 3] = 3.0  # diagonal neighbours: one region
    l[7, 7] = l[7, 8] = l[8, 7] = 4.0  # a heavier region
    alarms = extract_alarms(l, None, 0.5, geo)
    assert [a.n_cells for a in alarms] == [3, 2]


def test_tracker_ids_confirmation_discard_and_merge():
    geo = GridGeometry.flat((0.0, 0.0), 1.0, (50, 50))
    grid = FireGrid(geo)
    tr = AlarmTracker(
        AlarmConfig(threshold=0.5, period_s=1.0, confirm_probability=0.9, confirm_evaluations=2)
    )
    lo = grid.logodds.copy()

    def show(blobs, t):
        grid.logodds[:] = lo
        for (r, c), p in blobs:
            grid.logodds[r : r + 3, c : c + 3] = np.float32(logit(p))
        grid.time_s = t
        return tr.update(grid)

    live = show([((10, 10), 0.7), ((30, 30), 0.95)], 0.0)
    weak, strong = sorted(live, key=lambda a: a.region.mean_m[0])
    ids = {"weak": weak.id, "strong": strong.id}
    assert len(ids) == 2 and all(a.status is AlarmStatus.RAISED for a in live)
    assert show([((10, 10), 0.7), ((30, 30), 0.95)], 0.5) == live  # not due yet
    live = show([((11, 10), 0.7), ((30, 30), 0.95)], 1.0)
    by_id = {a.id: a for a in live}
    assert set(by_id) == set(ids.values())  # stable ids under small motion
    assert by_id[ids["strong"]].status is AlarmStatus.CONFIRMED
    assert by_id[ids["weak"]].status is AlarmStatus.RAISED
    live = show([((30, 30), 0.95)], 2.0)  # the weak alarm fell below threshold
    assert [a.id for a in live] == [ids["strong"]]
    assert tr.alarms[ids["weak"]].status is AlarmStatus.DISCARDED
    # a new region far away gets a new id; then two regions merge
    live = show([((30, 30), 0.95), ((30, 34), 0.8)], 3.0)
    new_id = max(a.id for a in live)
    assert new_id > max(ids.values())
    grid.logodds[:] = lo
    grid.logodds[30:33, 30:37] = np.float32(logit(0.95))
    grid.time_s = 4.0
    live = tr.update(grid)
    assert [a.id for a in live] == [ids["strong"]]
    assert tr.alarms[new_id].status is AlarmStatus.DISCARDED
    assert tr.alarms[new_id].merged_into == ids["strong"]
    assert len(tr.alarms[ids["strong"]].history) == 5


# -- the alarm's honest covariance: support, cell extent, border ---------------------------
PRIOR = 0.01


def _gaussian_logodds(geo, mu, cov, peak=0.98, background=PRIOR):
    """A blob ``p = b + (peak - b) exp(-q / 2)`` over a background ``b``."""
    d = geo.cell_xy() - np.asarray(mu)
    q = np.einsum("...i,ij,...j->...", d, np.linalg.inv(cov), d)
    return np.float32(logit(background + (peak - background) * np.exp(-0.5 * q)))


def test_one_cell_alarm_has_the_cells_extent():
    geo = GridGeometry.flat((0.0, 0.0), 2.0, (20, 20))
    l = np.full(geo.shape, np.float32(logit(PRIOR)))
    l[7, 4] = np.float32(logit(0.9))
    (alarm,) = extract_alarms(l, None, 0.5, geo, background=PRIOR)
    np.testing.assert_allclose(alarm.mean_m[:2], [9.0, 15.0])
    np.testing.assert_allclose(alarm.covariance_m2[:2, :2], np.eye(2) * 4.0 / 12.0, atol=1e-12)
    assert np.linalg.eigvalsh(alarm.covariance_m2[:2, :2]).min() > 0.0  # a finite NEES


def test_one_line_alarm_is_uniform_along_and_a_cell_across():
    geo = GridGeometry.flat((0.0, 0.0), 1.0, (30, 30))
    l = np.full(geo.shape, np.float32(logit(PRIOR)))
    l[12, 5:16] = np.float32(logit(0.8))  # 11 cells along x
    (alarm,) = extract_alarms(l, None, 0.5, geo, background=PRIOR)
    c = alarm.covariance_m2
    # a uniform segment 11 m long: 11^2 / 12 along it (discrete 10 * 12 / 12 plus one cell)
    assert c[0, 0] == pytest.approx(11.0**2 / 12.0, rel=1e-9)
    assert c[1, 1] == pytest.approx(1.0 / 12.0, rel=1e-9)
    assert c[0, 1] == pytest.approx(0.0, abs=1e-12)


def test_support_undoes_the_cut_at_the_threshold():
    """A Gaussian blob cut at its half-height: the region keeps ~1/3 of its variance."""
    geo = GridGeometry.flat((0.0, 0.0), 0.5, (160, 160))
    mu, cov = np.array([40.3, 38.8]), np.array([[9.0, 3.0], [3.0, 5.0]])
    l = _gaussian_logodds(geo, mu, cov)
    (cut,) = extract_alarms(l, None, 0.5, geo)  # eq. (16) as written
    (full,) = extract_alarms(l, None, 0.5, geo, background=PRIOR)
    expect = cov + np.eye(2) * 0.25 / 12.0  # the blob, plus the extent of a cell
    assert np.linalg.eigvalsh(cut.covariance_m2[:2, :2]).max() < 0.5 * np.linalg.eigvalsh(cov).max()
    np.testing.assert_allclose(full.mean_m[:2], mu, atol=0.01)
    np.testing.assert_allclose(full.covariance_m2[:2, :2], expect, rtol=0.01)
    assert full.support_cells > 5 * cut.n_cells and not full.at_border


def test_support_stops_where_the_ground_rises_again():
    geo = GridGeometry.flat((0.0, 0.0), 1.0, (60, 100))
    cov = np.eye(2) * 4.0
    a = _gaussian_logodds(geo, (30.0, 30.0), cov)
    b = _gaussian_logodds(geo, (45.0, 30.0), cov, peak=0.3)  # a bump under the threshold
    l = np.maximum(a, b)
    (alone,) = extract_alarms(a, None, 0.5, geo, background=PRIOR)
    (beside,) = extract_alarms(l, None, 0.5, geo, background=PRIOR)
    np.testing.assert_allclose(beside.mean_m[:2], alone.mean_m[:2], atol=0.05)
    np.testing.assert_allclose(beside.covariance_m2, alone.covariance_m2, rtol=0.05, atol=1e-6)


@pytest.mark.parametrize("side", ["west", "south", "north-east"])
def test_border_cut_blob_is_completed_by_symmetry(side):
    geo = GridGeometry.flat((0.0, 0.0), 1.0, (80, 80))
    cov = np.array([[4.0, 1.5], [1.5, 3.0]])
    mu = {"west": (1.0, 40.0), "south": (40.0, 0.5), "north-east": (79.2, 78.6)}[side]
    l = _gaussian_logodds(geo, mu, cov)
    (cut,) = extract_alarms(l, None, 0.5, geo)
    (alarm,) = extract_alarms(l, None, 0.5, geo, background=PRIOR)
    assert alarm.at_border
    assert np.hypot(*(cut.mean_m[:2] - mu)) > 0.3  # eq. (16) as written: pulled inward
    assert np.hypot(*(alarm.mean_m[:2] - mu)) < 0.15
    # one border: the mirror restores what was cut; a corner: only the quadrant opposite the
    # inside one comes back (the two side quadrants mirror onto each other, both outside)
    tol = 0.3 if side == "north-east" else 0.12
    np.testing.assert_allclose(alarm.covariance_m2[:2, :2], cov + np.eye(2) / 12.0, rtol=tol)


def test_slope_carries_the_cell_extent_into_the_vertical():
    geo = sloped_geometry(gx=0.3, gy=-0.1)
    l = np.full(geo.shape, np.float32(logit(PRIOR)))
    l[20, 30] = np.float32(logit(0.9))
    (alarm,) = extract_alarms(l, None, 0.5, geo, background=PRIOR)
    s2 = 0.25 / 12.0
    expect = np.array([[s2, 0.0, 0.3 * s2], [0.0, s2, -0.1 * s2], [0.3 * s2, -0.1 * s2, 0.1 * s2]])
    np.testing.assert_allclose(alarm.covariance_m2, expect, atol=1e-9)


def test_background_must_be_below_the_threshold():
    geo = GridGeometry.flat((0.0, 0.0), 1.0, (5, 5))
    with pytest.raises(FusionInputError, match=r"alarms\.background"):
        extract_alarms(np.zeros((5, 5), np.float32), None, 0.5, geo, background=0.6)


@pytest.mark.parametrize("prior", [0.01, 0.02, 0.05, 0.1])
def test_cells_left_at_the_prior_never_join_the_support(prior):
    geo = GridGeometry.flat((0.0, 0.0), 1.0, (200, 200))
    g = FireGrid(geo, GridConfig(prior=prior))
    g.logodds[100:103, 120:123] = np.float32(logit(0.9))
    (alarm,) = g.alarms()
    assert alarm.support_cells == 9 and not alarm.at_border
