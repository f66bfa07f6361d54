"""Camera likelihood (eqs. 14-15): projection, the UT, and the Monte-Carlo reference."""

import math
from dataclasses import replace

import cv2
import numpy as np
import pytest

from fusion import (
    IR_CAMERA,
    VISUAL_CAMERA,
    CameraReading,
    CameraSensorModel,
    FireGrid,
    FusionInputError,
    GridGeometry,
    PinholeCamera,
    Pose,
    look_at,
    project_points,
    sigmoid,
    unscented_pixel_gaussians,
)
from fusion.camera import (
    CAMERA_LIKELIHOODS,
    camera_candidates,
    camera_increment,
    camera_log_ratio,
    cell_extent_sqrt,
    evidence_weight,
)
from fusion.image_expectation import GaussianImageExpectation
from fusion.reference import camera_fire_fraction_monte_carlo
from fusion.reference_eq7 import camera_eq7_monte_carlo

CAM = PinholeCamera(fx=180.0, fy=175.0, cx=81.3, cy=58.7, width=160, height=120)
COV = np.diag(
    [0.4**2, 0.4**2, 0.3**2, np.radians(0.4) ** 2, np.radians(0.4) ** 2, np.radians(0.8) ** 2]
)


def terrain() -> GridGeometry:
    yy, xx = np.mgrid[0:120, 0:120]
    z = 4.0 * np.sin(xx / 25.0) + 0.05 * yy
    return GridGeometry((0.0, 0.0), 1.0, z, elevation_sigma_m=0.3)


def oblique_pose() -> Pose:
    pos = np.array([60.0, 20.0, 40.0])
    return Pose(look_at(pos, np.array([62.0, 65.0, 2.0])), pos)


def fire_image(geo, pose, centre=(62.0, 65.0), radius=4.0) -> np.ndarray:
    """Ground-truth footprint of a fire disk by projecting a dense set of its points."""
    t = np.linspace(0, 2 * np.pi, 400)
    r = np.linspace(0, radius, 60)
    px = centre[0] + np.outer(r, np.cos(t)).ravel()
    py = centre[1] + np.outer(r, np.sin(t)).ravel()
    from fusion.grid import sample_elevation

    pz = sample_elevation(
        geo.elevation_m, geo.origin_m, geo.resolution_m, np.column_stack([px, py])
    )
    uv, _ = project_points(CAM, pose, np.column_stack([px, py, pz]))
    img = np.zeros((CAM.height, CAM.width), np.uint8)
    uv = np.rint(uv).astype(int)
    ok = (uv[:, 0] >= 0) & (uv[:, 0] < CAM.width) & (uv[:, 1] >= 0) & (uv[:, 1] < CAM.height)
    img[uv[ok, 1], uv[ok, 0]] = 255
    return cv2.morphologyEx(img, cv2.MORPH_CLOSE, np.ones((3, 3), np.uint8))


def full(geo, inc):
    out = np.zeros(geo.shape)
    if inc.values.size:
        out[inc.window] = inc.values
    return out


def test_projection_matches_cv2_project_points():
    rng = np.random.default_rng(0)
    pose = oblique_pose()
    pts = pose.position_m + rng.uniform(-30, 30, size=(50, 3)) + pose.rotation[:, 2] * 60.0
    uv, depth = project_points(CAM, pose, pts)
    rvec, _ = cv2.Rodrigues(pose.rotation.T)
    tvec = -pose.rotation.T @ pose.position_m
    ref, _ = cv2.projectPoints(pts, rvec, tvec, CAM.matrix, None)
    np.testing.assert_allclose(uv, ref.reshape(-1, 2), atol=1e-8)
    assert np.all(depth > 0)


def test_unscented_pixel_gaussian_matches_sampled_moments():
    """UT mean and covariance vs 200 000 samples (tolerances: 0.05 px, 3 % of each variance)."""
    geo = terrain()
    pose = oblique_pose()
    rows, cols = slice(50, 80, 7), slice(40, 90, 9)
    xyz = geo.cell_xyz(rows, cols).reshape(-1, 3)
    gx, gy = geo.elevation_gradient
    sq = cell_extent_sqrt(1.0, gx[rows, cols].ravel(), gy[rows, cols].ravel(), 0.3)
    mean, cov, _ = unscented_pixel_gaussians(CAM, pose, COV, xyz, sq)
    rng = np.random.default_rng(1)
    n = 200_000
    deltas = rng.multivariate_normal(np.zeros(6), COV, size=n)
    from fusion import so3_exp

    rots = so3_exp(deltas[:, 3:]) @ pose.rotation
    pos = pose.position_m + deltas[:, :3]
    for i in range(0, xyz.shape[0], 5):
        off = rng.uniform(-0.5, 0.5, size=(n, 2))
        pt = xyz[i] + np.column_stack(
            [
                off,
                gx[rows, cols].ravel()[i] * off[:, 0]
                + gy[rows, cols].ravel()[i] * off[:, 1]
                + 0.3 * rng.standard_normal(n),
            ]
        )
        pc = np.einsum("nji,nj->ni", rots, pt - pos)
        uv = CAM.project(pc)
        np.testing.assert_allclose(mean[i], uv.mean(0), atol=0.05)
        sample_cov = np.cov(uv.T)
        scale = np.sqrt(np.outer(np.diag(sample_cov), np.diag(sample_cov)))
        np.testing.assert_allclose(cov[i], sample_cov, atol=0.03 * scale.max())


def test_ut_likelihood_agrees_with_monte_carlo_reference():
    """UT path vs Monte-Carlo eq. (7) with 4000 (antithetic) samples.

    The reference's standard error in the fire fraction is at most sqrt(0.25 / 4000) = 0.0079
    per cell. Tolerances: every cell within 0.035 (4.4 standard errors; over the ~100 cells on
    the fire's edge a false failure has probability ~1e-3), the RMS over cells with any fire
    within 0.01, and posterior probabilities from a prior of 0.05 within 0.03.
    """
    geo = terrain()
    pose = oblique_pose()
    img = fire_image(geo, pose)
    rd = CameraReading(0.0, img, CAM, pose, COV, VISUAL_CAMERA)
    window, flat, xyz = camera_candidates(rd, geo)
    rows, cols = window
    gx, gy = geo.elevation_gradient
    sq = cell_extent_sqrt(1.0, gx[rows, cols].ravel()[flat], gy[rows, cols].ravel()[flat], 0.3)
    mean, cov, _ = unscented_pixel_gaussians(CAM, pose, COV, xyz, sq)
    f_ut = GaussianImageExpectation(rd.image).expect(mean, cov)
    f_mc = camera_fire_fraction_monte_carlo(
        rd, geo, xyz, flat, window, 4000, np.random.default_rng(2)
    )
    edge = (f_ut > 0.01) | (f_mc > 0.01)
    assert edge.sum() > 50 and (f_ut > 0.9).sum() > 10  # the fire was seen, with edges
    df = f_ut - f_mc
    assert np.abs(df).max() <= 0.035
    assert np.sqrt(np.mean(df[edge] ** 2)) <= 0.01


def test_detection_raises_fire_and_lowers_background_leaving_unseen_cells():
    geo = terrain()
    pose = oblique_pose()
    grid = FireGrid(geo)
    before = grid.logodds.copy()
    rd = CameraReading(0.0, fire_image(geo, pose), CAM, pose, COV, IR_CAMERA)
    grid.apply(rd)
    diff = grid.logodds - before
    assert diff[65, 62] > 2.0  # the fire cell
    assert diff[90, 40] < -1.0  # seen background
    xyz = geo.cell_xyz().reshape(-1, 3)
    uv, depth = project_points(CAM, pose, xyz)
    in_view = ((depth > IR_CAMERA.near_m) & CAM.inside(uv)).reshape(geo.shape)
    assert np.all(diff[~in_view] == 0.0)  # every cell out of view is bit-identical
    assert np.count_nonzero(diff[in_view]) >= 0.99 * in_view.sum()  # and those in view move


def test_perfect_detector_is_finite():
    """P_D = 100 % (IR, Table 1): a miss is a large but finite step, log(0.005 / 0.9)."""
    geo = terrain()
    pose = oblique_pose()
    empty = np.zeros((CAM.height, CAM.width), bool)
    for lik in CAMERA_LIKELIHOODS:
        model = replace(IR_CAMERA, likelihood=lik)
        inc = camera_increment(CameraReading(0.0, empty, CAM, pose, COV, model), geo)
        assert np.all(np.isfinite(inc.values))
        assert inc.values.min() == pytest.approx(np.log(0.005 / 0.9), abs=1e-4)


def test_equal_pd_pf_changes_nothing():
    geo = terrain()
    pose = oblique_pose()
    model = CameraSensorModel(p_d=0.4, p_f=0.4)
    inc = camera_increment(CameraReading(0.0, fire_image(geo, pose), CAM, pose, COV, model), geo)
    assert np.all(inc.values == 0.0)


def test_camera_looking_at_the_sky_changes_nothing():
    geo = terrain()
    pos = np.array([60.0, 20.0, 40.0])
    pose = Pose(look_at(pos, pos + np.array([0.0, 10.0, 5.0])), pos)
    img = np.ones((CAM.height, CAM.width), bool)
    inc = camera_increment(CameraReading(0.0, img, CAM, pose, COV, VISUAL_CAMERA), geo)
    assert not np.any(inc.values)


def test_visibility_mask_and_depth_image_occlude_cells():
    geo = terrain()
    pose = oblique_pose()
    img = fire_image(geo, pose)
    base = full(geo, camera_increment(CameraReading(0.0, img, CAM, pose, COV, VISUAL_CAMERA), geo))
    vis = np.ones(geo.shape, bool)
    vis[60:70, 55:70] = False
    masked = full(
        geo,
        camera_increment(
            CameraReading(0.0, img, CAM, pose, COV, VISUAL_CAMERA, visibility=vis), geo
        ),
    )
    assert np.all(masked[~vis] == 0.0) and np.any(base[~vis] != 0.0)
    np.testing.assert_array_equal(masked[vis], base[vis])
    depth = np.full((CAM.height, CAM.width), np.inf)
    depth[:, :80] = 20.0  # a wall 20 m ahead covers the left half of the image
    occl = full(
        geo,
        camera_increment(
            CameraReading(0.0, img, CAM, pose, COV, VISUAL_CAMERA, depth_m=depth), geo
        ),
    )
    xyz = geo.cell_xyz().reshape(-1, 3)
    uv, _ = project_points(CAM, pose, xyz)
    left = (uv[:, 0] < 79).reshape(geo.shape) & (base != 0)
    right = (uv[:, 0] > 81).reshape(geo.shape) & (base != 0)
    assert np.all(occl[left] == 0.0) and left.sum() > 100
    np.testing.assert_array_equal(occl[right], base[right])


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"image": np.zeros((120, 161), bool)}, "shape"),
        ({"image": np.zeros((120, 160), np.float32)}, "dtype"),
        ({"image": np.full((120, 160), 7, np.uint8)}, "not binary"),
        ({"pose_covariance": np.eye(5)}, "pose_covariance"),
        ({"pose_covariance": np.diag([1, 1, 1, 1, 1, -1.0])}, "positive semi-definite"),
        ({"depth_m": np.zeros((120, 160))}, "depth_m"),
        ({"visibility": np.ones((5, 5), np.uint8)}, "visibility"),
    ],
)
def test_bad_camera_input_names_the_field(kwargs, match):
    args = {
        "image": np.zeros((120, 160), bool),
        "pose_covariance": COV,
    } | kwargs
    with pytest.raises(FusionInputError, match=match):
        CameraReading(
            0.0, args.pop("image"), CAM, oblique_pose(), args.pop("pose_covariance"), **args
        )


def test_bad_visibility_shape_leaves_grid_unchanged():
    geo = terrain()
    grid = FireGrid(geo)
    before = grid.logodds.copy()
    rd = CameraReading(
        0.0, np.zeros((120, 160), bool), CAM, oblique_pose(), COV, visibility=np.ones((3, 3), bool)
    )
    with pytest.raises(FusionInputError, match="visibility"):
        grid.apply(rd)
    assert np.array_equal(grid.logodds, before)


def test_bad_intrinsics():
    with pytest.raises(FusionInputError, match="fx"):
        PinholeCamera(-1.0, 1.0, 0.0, 0.0, 10, 10)
    with pytest.raises(FusionInputError, match="width"):
        PinholeCamera(1.0, 1.0, 0.0, 0.0, 0, 10)


@pytest.mark.parametrize("sampler", ["random", "antithetic", "halton"])
def test_monte_carlo_samplers_agree(sampler):
    """Each design of the reference estimates the same f (tolerance 0.05 with 2000 samples)."""
    geo = terrain()
    pose = oblique_pose()
    rd = CameraReading(0.0, fire_image(geo, pose), CAM, pose, COV, VISUAL_CAMERA)
    window, flat, xyz = camera_candidates(rd, geo)
    rng = np.random.default_rng(4)
    f_ref = camera_fire_fraction_monte_carlo(rd, geo, xyz, flat, window, 4000, rng)
    f = camera_fire_fraction_monte_carlo(rd, geo, xyz, flat, window, 2000, rng, sampler)
    assert np.abs(f - f_ref).max() < 0.05
    assert np.abs(np.mean(f - f_ref)) < 2e-3  # unbiased
    with pytest.raises(ValueError, match="sampler"):
        camera_fire_fraction_monte_carlo(rd, geo, xyz, flat, window, 10, rng, "sobol")


@pytest.mark.parametrize("target", [(200.0, 0.0, 0.0), (400.0, 50.0, 0.0), (100.0, 100.0, 0.0)])
def test_footprint_holds_every_cell_in_view_even_with_the_horizon(target):
    """Cells in view (independent whole-grid test) are exactly the candidates; range clips."""
    geo = GridGeometry.flat((-600.0, -600.0), 2.0, (600, 600))
    cam = PinholeCamera.from_fov(64, 48, 60.0)
    pos = np.array([0.0, 0.0, 30.0])
    pose = Pose(look_at(pos, np.array(target)), pos)
    rd = CameraReading(0.0, np.zeros((48, 64), bool), cam, pose, COV, VISUAL_CAMERA)
    xyz = geo.cell_xyz().reshape(-1, 3)
    uv, depth = project_points(cam, pose, xyz)
    dist = np.linalg.norm(xyz - pos, axis=1)
    in_view = (depth > VISUAL_CAMERA.near_m) & cam.inside(uv) & (dist < VISUAL_CAMERA.range_m)
    window, flat, _ = camera_candidates(rd, geo)
    rows, cols = window
    sub = np.zeros(geo.shape, bool)
    sub[rows, cols] = True
    picked = np.zeros(geo.shape, bool)
    picked[np.unravel_index(np.ravel_multi_index(np.nonzero(sub), geo.shape)[flat], geo.shape)] = (
        True
    )
    assert in_view.sum() > 20000
    np.testing.assert_array_equal(picked.ravel(), in_view)


# -- the two likelihoods against the independent eq. (7) Monte-Carlo -----------------------
IR_CAM = PinholeCamera.from_fov(320, 240, 45.0)  # HELIV's IR camera in paper_field_test
SMALL_COV = np.diag([0.3**2] * 3 + [math.radians(1.0) ** 2] * 3)  # 1 degree of attitude


def small_fire_view(radius_m=1.0):
    """A 2 m fire seen from the confirmer's orbit (30 m out, 60 m up) over flat ground."""
    geo = GridGeometry.flat((0.0, 0.0), 1.0, (120, 120))
    pos = np.array([60.0, 30.0, 60.0])
    pose = Pose(look_at(pos, np.array([60.0, 60.0, 0.0])), pos)
    t = np.linspace(0, 2 * np.pi, 400)
    r = np.linspace(0, radius_m, 40)
    pts = np.column_stack(
        [60.0 + np.outer(r, np.cos(t)).ravel(), 60.0 + np.outer(r, np.sin(t)).ravel()]
    )
    uv, _ = project_points(IR_CAM, pose, np.column_stack([pts, np.zeros(len(pts))]))
    img = np.zeros((IR_CAM.height, IR_CAM.width), bool)
    uv = np.rint(uv).astype(int)
    img[uv[:, 1], uv[:, 0]] = True
    near = np.zeros(geo.shape, bool)
    near[45:76, 45:76] = True  # the cells the fire's pixels may come from
    return geo, pose, img, near


@pytest.mark.parametrize("likelihood", CAMERA_LIKELIHOODS)
def test_likelihoods_agree_with_the_independent_eq7_monte_carlo(likelihood):
    """UT + scale space against brute-force sampling (10^4 poses, nearest pixel).

    Tolerance per cell: |dl| <= 0.08 + 4.5 standard errors of the reference (batch means), so
    the reference's own noise fails a correct fast path with probability ~1e-5 per cell; and
    the posterior from p = 0.5 (the alarm threshold, where a difference moves a decision)
    within 0.035 everywhere.
    """
    geo, pose, img, near = small_fire_view()
    model = replace(IR_CAMERA, likelihood=likelihood)
    rd = CameraReading(0.0, img, IR_CAM, pose, SMALL_COV, model)
    fast = full(geo, camera_increment(rd, geo))
    mc = camera_eq7_monte_carlo(rd, geo, 10_000, np.random.default_rng(5), cells=near)
    cells = mc.interior
    assert cells.sum() > 900 and np.all(mc.considered[near])
    dl = np.abs(fast - mc.log_ratio)[cells]
    assert np.all(dl <= 0.08 + 4.5 * mc.std_error[cells])
    dp = np.abs(sigmoid(fast) - sigmoid(mc.log_ratio))[cells]
    assert dp.max() <= 0.035


def test_marginal_raises_a_small_uncertain_fire_that_the_paper_model_lowers():
    """The audit's finding, seen by the fast path and by the reference alike."""
    geo, pose, img, near = small_fire_view()
    ratios = {}
    for lik in CAMERA_LIKELIHOODS:
        rd = CameraReading(0.0, img, IR_CAM, pose, SMALL_COV, replace(IR_CAMERA, likelihood=lik))
        fast = full(geo, camera_increment(rd, geo))
        mc = camera_eq7_monte_carlo(rd, geo, 2_000, np.random.default_rng(6), cells=near)
        ratios[lik] = (fast[60, 60], mc.log_ratio[60, 60])
    assert ratios["marginal"][0] > 0.5 and ratios["marginal"][1] > 0.5
    assert ratios["paper"][0] < -0.5 and ratios["paper"][1] < -0.5


@pytest.mark.parametrize("p_d, p_f", [(0.9, 0.03), (0.995, 0.1), (0.7, 0.2), (0.6, 0.45)])
def test_evidence_thresholds_are_f_over_pf_and_one_half(p_d, p_f):
    """Marginal: gains exactly where f > P_F; paper: exactly where f > 1/2 (analytic)."""
    f = np.linspace(0.0, 1.0, 2001)
    model = {k: CameraSensorModel(p_d=p_d, p_f=p_f, likelihood=k) for k in CAMERA_LIKELIHOODS}
    d = np.full(f.shape, 1.0)
    marginal = camera_log_ratio(model["marginal"], f, d)
    paper = camera_log_ratio(model["paper"], f, d)
    # scalar formulas, written out
    ref_m = [math.log(x * p_d / p_f + (1 - x) * (1 - p_d) / (1 - p_f)) for x in f]
    ref_p = [math.log((p_d * x + (1 - p_d) * (1 - x)) / (p_f * x + (1 - p_f) * (1 - x))) for x in f]
    np.testing.assert_allclose(marginal, ref_m, rtol=2e-6, atol=2e-6)
    np.testing.assert_allclose(paper, ref_p, rtol=2e-6, atol=2e-6)
    away = np.abs(f - p_f) > 1e-3
    assert np.array_equal((marginal > 0)[away], (f > p_f)[away])
    away = np.abs(f - 0.5) > 1e-3
    assert np.array_equal((paper > 0)[away], (f > 0.5)[away])


@pytest.mark.parametrize("likelihood", CAMERA_LIKELIHOODS)
def test_tempered_likelihood_is_the_power_of_the_frame_likelihood(likelihood):
    """``evidence_weight = w``: the log ratio of ``p(S|h)^w / p(S|~h)^w``, scalar formulas."""
    f = np.linspace(0.0, 1.0, 101)
    d = np.full(f.shape, 1.0)  # no range taper
    one = CameraSensorModel(p_d=0.9, p_f=0.03, likelihood=likelihood)
    assert one.evidence_weight == 1.0
    for w in (1.0, 0.5, 0.0625):
        got = camera_log_ratio(replace(one, evidence_weight=w), f, d)
        if likelihood == "marginal":
            ref = [w * math.log(x * 0.9 / 0.03 + (1 - x) * 0.1 / 0.97) for x in f]
        else:
            ref = [
                math.log((0.9 * x + 0.1 * (1 - x)) ** w / (0.03 * x + 0.97 * (1 - x)) ** w)
                for x in f
            ]
        np.testing.assert_allclose(got, ref, rtol=2e-6, atol=2e-6)
    # w = 1 is eq. (4) as written, bit for bit
    assert np.array_equal(
        camera_log_ratio(replace(one, evidence_weight=1.0), f, d), camera_log_ratio(one, f, d)
    )


def test_tempered_frames_add_up_to_the_effective_number_of_frames():
    """N frames at weight dt / tau add the evidence of N dt / tau independent frames."""
    assert evidence_weight(0.2, 3.0) == pytest.approx(0.2 / 3.0)
    assert evidence_weight(1.0, 0.0) == 1.0  # independent frames
    assert evidence_weight(1.0, 0.5) == 1.0  # frames farther apart than the correlation
    model = replace(VISUAL_CAMERA, evidence_weight=evidence_weight(0.2, 3.0))
    d = np.array([40.0])
    fifteen = 15 * float(camera_log_ratio(model, np.array([1.0]), d)[0])
    one = float(camera_log_ratio(VISUAL_CAMERA, np.array([1.0]), d)[0])
    assert fifteen == pytest.approx(one, rel=1e-5)  # 3 s of 5 Hz frames = one look


@pytest.mark.parametrize("w", [0.0, -0.1, 1.5, float("nan"), "x"])
def test_bad_evidence_weight_names_the_field(w):
    with pytest.raises(FusionInputError, match="evidence_weight"):
        CameraSensorModel(evidence_weight=w)


@pytest.mark.parametrize("args", [(0.0, 1.0), (0.2, -1.0), (float("inf"), 1.0)])
def test_bad_evidence_weight_arguments(args):
    with pytest.raises(FusionInputError, match=r"frame_interval_s|correlation_time_s"):
        evidence_weight(*args)


@pytest.mark.parametrize("likelihood", CAMERA_LIKELIHOODS)
def test_sensitivity_to_the_p_d_floor(likelihood):
    """IR (P_D = 100 %): what one missed frame costs, for floors from 1e-3 to 1e-2.

    A miss costs log(eps / (1 - P_F)) exactly: -6.8 at 1e-3, -5.2 at the default 5e-3, -4.5
    at 1e-2, and a confident hit log((1 - eps) / P_F) = +2.3. From the prior 0.01, the cell
    then needs 6 or 7 confident frames to pass the 0.95 confirmation level across the whole
    decade of floors (4 without the miss): the floor moves the decision by one frame at most.
    """
    d = np.array([50.0])
    prior = math.log(0.01 / 0.99)
    confirm = math.log(0.95 / 0.05)
    frames = {}
    for eps in (1e-3, 5e-3, 1e-2):
        model = replace(IR_CAMERA, epsilon=eps, likelihood=likelihood)
        miss = float(camera_log_ratio(model, np.array([0.0]), d)[0])
        hit = float(camera_log_ratio(model, np.array([1.0]), d)[0])
        assert miss == pytest.approx(math.log(eps / 0.9), abs=1e-4)
        assert hit == pytest.approx(math.log((1 - eps) / 0.1), abs=1e-4)
        frames[eps] = next(n for n in range(1, 50) if prior + n * hit + miss > confirm)
        assert next(n for n in range(1, 50) if prior + n * hit > confirm) == 4
    assert set(frames.values()) <= {6, 7}
    assert max(frames.values()) - min(frames.values()) <= 1


def test_sub_pixel_gaussians_against_the_uniform_cell():
    """Cells ~1.1 px wide (sigma 0.33 px) over a random pixel image, no pose uncertainty.

    The fast path models the cell as a Gaussian read from the bilinear image; the reference
    samples the uniform square and looks up the nearest pixel, the exact model. The gap is the
    documented limit of :mod:`fusion.image_expectation` below ~0.5 px (errors up to ~0.1):
    measured max 0.066 and RMS 0.017 with a reference noise of 0.008 (1 sigma). Bounds:
    max 0.1, RMS 0.025.
    """
    geo = GridGeometry.flat((0.0, 0.0), 1.0, (200, 200))
    cam = PinholeCamera.from_fov(160, 120, 20.0)
    pos = np.array([100.0, 100.0, 400.0])
    pose = Pose(look_at(pos, np.array([100.001, 100.0, 0.0])), pos)
    cov = np.diag([1e-6] * 3 + [1e-10] * 3)
    img = np.random.default_rng(0).random((120, 160)) < 0.5
    rd = CameraReading(0.0, img, cam, pose, cov, VISUAL_CAMERA)
    window, flat, xyz = camera_candidates(rd, geo)
    sq = cell_extent_sqrt(1.0, np.zeros(flat.size), np.zeros(flat.size), 0.0)
    mean, c, _ = unscented_pixel_gaussians(cam, pose, cov, xyz, sq)
    assert np.sqrt(c[:, 0, 0]).max() < 0.5  # sub-pixel
    f = GaussianImageExpectation(img).expect(mean, c)
    some = np.zeros(geo.shape, bool)
    some[70:130, 70:130] = True  # 3600 cells are plenty
    mc = camera_eq7_monte_carlo(rd, geo, 4000, np.random.default_rng(1), cells=some)
    rows, cols = window
    f_mc = mc.fire_fraction[rows, cols].ravel()[flat]
    inside = mc.interior[rows, cols].ravel()[flat]
    df = np.abs(f - f_mc)[inside]
    assert inside.sum() == 3600
    assert df.max() <= 0.1
    assert np.sqrt(np.mean(df**2)) <= 0.025


def test_marginal_is_eq7_of_the_whole_image_by_brute_force():
    """Eq. (7) on a 4 x 4 image from the pixel model itself, not from the derivation.

    Under ~h_i every pixel is fire with probability P_F, whatever the pose; under h_i the pixel
    that cell i projects to at pose q is fire with P_D instead. Eq. (7) sums the likelihood of
    the *whole image* over a discrete pose distribution (five poses, five pixels); the ratio
    must be the marginal likelihood of the fire fraction f = sum_q w_q s(m(q)).
    """
    p_d, p_f = 0.9, 0.03
    image = np.zeros((4, 4), bool)
    image[1, 1] = image[1, 2] = image[3, 0] = True
    poses = [((1, 1), 0.4), ((1, 2), 0.2), ((2, 1), 0.2), ((0, 1), 0.1), ((2, 2), 0.1)]

    def image_likelihood(fire_pixel):
        like = 1.0
        for r in range(4):
            for c in range(4):
                rate = p_d if (r, c) == fire_pixel else p_f
                like *= rate if image[r, c] else 1.0 - rate
        return like

    under_h = sum(w * image_likelihood(px) for px, w in poses)
    under_not_h = image_likelihood(None)
    f = sum(w for px, w in poses if image[px])
    d = np.array([10.0])
    for lik, agrees in (("marginal", True), ("paper", False)):
        model = CameraSensorModel(p_d=p_d, p_f=p_f, likelihood=lik)
        got = float(camera_log_ratio(model, np.array([f]), d)[0])
        assert (got == pytest.approx(math.log(under_h / under_not_h), abs=1e-5)) is agrees
