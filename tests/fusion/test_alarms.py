"""Alarms (eq. 16) and their tracking."""

import numpy as np
import pytest

from fusion import (
    AlarmConfig,
    AlarmStatus,
    AlarmTracker,
    FireGrid,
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
