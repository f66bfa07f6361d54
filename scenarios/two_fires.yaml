# Two simultaneous fires 90 m apart: two alarms, the confirmer serves both (nearest first).
name: two_fires
description: >
  Two simultaneous fires 90 m apart. Two alarms are raised during the sweep; the confirmer
  visits the nearest first, then the other. Expected: both confirmed, each within 3 m, no
  fire missed.
seed: 5
duration_s: 800
world:
  terrain: {source: fractal, size_m: 400, resolution_m: 2, relief_m: 12, roughness: 0.3}
  fires:
    - {id: east, position_m: [240, 190], diameter_m: 2.0}
    - {id: west, position_m: [160, 230], diameter_m: 2.0}
fleet:
  - name: marvin
    kind: marvin
    role: searcher
    start_m: [130, 130, 10]
    sensors:
      uv: {rate_hz: 1.0}
  - name: heliv
    kind: heliv
    role: confirmer
    start_m: [120, 120, 10]
    sensors:
      ir: {rate_hz: 1.0, width_px: 320, height_px: 240, hfov_deg: 45, supersample: 2}
mission:
  search_area_m: [140, 260, 140, 260]
  spacing_m: 10
  altitude_agl_m: 30
  speed_m_s: 8
  dispatch: {policy: nearest, orbit_radius_m: 30, orbit_altitude_m: 60, orbit_speed_m_s: 5}
fuser: {resolution_m: 1.0, prior: 0.01, alarm_period_s: 5.0}
expect:
  detection.missed_fires: [0, 0]
  detection.true_alarms_confirmed: [2, 2]
  detection.final_error_m: [0, 3]
claims:
  - name: every fire is confirmed
    when: {detection.missed_fires: [0, 0]}
    at_least: 0.8
  - name: every confirmed fire is localised within 3 m
    when: {detection.final_error_m: [null, 3]}
    at_least: 0.8
  - name: a false alarm is confirmed
    when: {detection.false_alarms_confirmed: [1, null]}
    at_most: 0.2
  - name: the confirmed alarms' covariance is consistent (NEES within the chi2(2) 99 % point)
    when: {consistency.nees_mean: [null, 9.21]}
    at_least: 0.8
  - name: both fires are confirmed by their own alarms
    when: {detection.true_alarms_confirmed: [2, null]}
    at_least: 0.8
quick:
  mission: {search_area_m: [150, 250, 180, 240], spacing_m: 10}
