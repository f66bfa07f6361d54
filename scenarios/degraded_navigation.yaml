# Degraded navigation: MARVIN's navigation errors twice its preset (GPS bias of 4 m,
# attitude biases of 1-4 degrees), HELIV's one and a half times. The fuser receives the pose
# estimates with their honest covariances: eq. (7)'s pose sampling spreads each UV reading
# over where the sensor may have looked, and the unscented transform spreads each IR pixel.
# The UV alarm can land metres from the fire; the IR views around it must find the fire and
# confirm it where it is. (Eq. 15 gives a cell positive evidence only when more than half of
# its pixel Gaussian is segmented fire, so the fire must look larger than the camera's pose
# uncertainty: a 4 m fire seen from 67 m, against about 7 px of uncertainty.)
name: degraded_navigation
description: >
  Degraded navigation. MARVIN's navigation errors are twice its preset, HELIV's one
  and a half times; the UV readings sample the pose covariance (eq. 7, 16 samples) and the IR
  camera's projections go through the unscented transform. Expected: the 4 m fire confirmed
  within 5 m, no false alarm left confirmed.
seed: 6
duration_s: 700
world:
  terrain: {source: fractal, size_m: 400, resolution_m: 2, relief_m: 10, roughness: 0.3}
  fires:
    - {id: brush, position_m: [205, 195], diameter_m: 4.0}
fleet:
  - name: marvin
    kind: marvin
    role: searcher
    start_m: [130, 130, 10]
    navigation_scale: 2.0
    sensors:
      uv: {rate_hz: 1.0}
  - name: heliv
    kind: heliv
    role: confirmer
    start_m: [120, 120, 10]
    navigation_scale: 1.5
    sensors:
      ir: {rate_hz: 1.0, width_px: 320, height_px: 240, hfov_deg: 45, supersample: 2}
mission:
  search_area_m: [140, 260, 140, 260]
  spacing_m: 10
  altitude_agl_m: 30
  speed_m_s: 8
  dispatch: {orbit_radius_m: 30, orbit_altitude_m: 60, orbit_speed_m_s: 5, turns: 2}
fuser: {resolution_m: 1.0, prior: 0.01, alarm_period_s: 5.0, uv_pose_samples: 16}
expect:
  detection.missed_fires: [0, 0]
  detection.final_error_m: [0, 5]
  detection.false_alarms_confirmed: [0, 0]
claims:
  - name: the fire is confirmed
    when: {detection.missed_fires: [0, 0]}
    at_least: 0.8
  - name: the fire is localised within 5 m
    when: {detection.final_error_m: [null, 5]}
    at_least: 0.8
  - name: a false alarm is confirmed
    when: {detection.false_alarms_confirmed: [1, null]}
    at_most: 0.2
  - name: the confirmed alarms' covariance is consistent (NEES within the chi2(2) 99 % point)
    when: {consistency.nees_mean: [null, 9.21]}
    at_least: 0.8
quick:
  mission: {search_area_m: [160, 240, 170, 230], spacing_m: 10}
