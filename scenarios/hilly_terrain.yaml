# Hilly real terrain: a 400 m window of the USGS Jacksboro-fault DEM (matplotlib's sample
# data), resampled to 2 m. The searcher follows the ground at 30 m; the grid's cells carry the
# DEM's elevations, so the UV footprint and the camera projections land on the slopes.
name: hilly_terrain
description: >
  Hilly real terrain. A 400 m window of the USGS Jacksboro DEM (tens of metres of relief);
  a 2 m fire on a slope, the searcher terrain-following at 30 m. Expected: the fire confirmed
  within 4 m.
seed: 3
duration_s: 700
world:
  terrain: {source: jacksboro, size_m: 400, resolution_m: 2, window_origin_m: [23900, 18320]}
  fires:
    - {id: slope_fire, position_m: [210, 190], diameter_m: 2.0}
  clutter: {density_scale: 0.6}
fleet:
  - name: marvin
    kind: marvin
    role: searcher
    start_m: [130, 130, 15]
    sensors:
      uv: {rate_hz: 1.0}
  - name: heliv
    kind: heliv
    role: confirmer
    start_m: [120, 120, 15]
    sensors:
      ir: {rate_hz: 1.0, width_px: 320, height_px: 240, hfov_deg: 45, supersample: 2}
mission:
  search_area_m: [140, 260, 140, 260]
  spacing_m: 10
  altitude_agl_m: 30
  speed_m_s: 8
  dispatch: {orbit_radius_m: 30, orbit_altitude_m: 60, orbit_speed_m_s: 5}
fuser: {resolution_m: 1.0, prior: 0.01, alarm_period_s: 5.0}
expect:
  detection.missed_fires: [0, 0]
  detection.false_alarms_confirmed: [0, 0]
  detection.final_error_m: [0, 4]
claims:
  - name: the fire is confirmed
    when: {detection.missed_fires: [0, 0]}
    at_least: 0.8
  - name: the fire is localised within 4 m
    when: {detection.final_error_m: [null, 4]}
    at_least: 0.8
  - name: a false alarm is confirmed
    when: {detection.false_alarms_confirmed: [1, null]}
    at_most: 0.2
  - name: the confirmed alarms' covariance is consistent (NEES within the chi2(2) 99 % point)
    when: {consistency.nees_mean: [null, 9.21]}
    at_least: 0.8
quick:
  mission: {search_area_m: [170, 250, 160, 220], spacing_m: 10}
