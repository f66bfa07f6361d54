# IR clutter: sun-heated rocks and roofs around the fire, in the IR
# camera's views of it. The trained IR threshold must keep them out of the segmentation (or
# the grid must discard what it lets through); the fire must still be confirmed and localised.
# Measured limit of the reference chain (not part of this scenario): a 16 m sun-heated asphalt
# pad 40 m from the fire, in the confirmer's views, crosses the trained threshold in every
# frame, and the fuser, which takes frames as independent evidence (as the paper does),
# confirms it as a fire within 15 s (seed 1, full run).
name: ir_clutter
description: >
  IR clutter. Sun-heated rocks and dark roofs (320-335 K)
  lie 15-45 m around a 2 m shrub fire, inside every IR view of it. Expected: the fire
  confirmed within 3 m and no false alarm left confirmed.
seed: 1
duration_s: 700
world:
  terrain: {source: fractal, size_m: 400, resolution_m: 2, relief_m: 10, roughness: 0.3}
  fires:
    - {id: shrub, position_m: [200, 200], diameter_m: 2.0}
  distractors:
    - {id: rock_a, kind: hot_rock, position_m: [215, 205]}
    - {id: rock_b, kind: hot_rock, position_m: [185, 215]}
    - {id: rock_c, kind: hot_rock, position_m: [205, 180]}
    - {id: roof_a, kind: hot_roof, position_m: [230, 190]}
    - {id: roof_b, kind: hot_roof, position_m: [170, 195]}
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
  dispatch: {orbit_radius_m: 30, orbit_altitude_m: 60, orbit_speed_m_s: 5}
fuser: {resolution_m: 1.0, prior: 0.01, alarm_period_s: 5.0}
expect:
  detection.missed_fires: [0, 0]
  detection.false_alarms_confirmed: [0, 0]
  detection.final_error_m: [0, 3]
claims:
  - name: the fire is confirmed
    when: {detection.missed_fires: [0, 0]}
    at_least: 0.8
  - name: the fire is localised within 3 m
    when: {detection.final_error_m: [null, 3]}
    at_least: 0.8
  # a known defect, stated as its rate: a sun-heated rock or roof crosses the trained IR
  # threshold in every frame of a view, and the grid, which takes the frames as independent
  # evidence (the paper's assumption), confirms it (3 of 20 quick seeds)
  - name: "known defect: a clutter false alarm is confirmed"
    when: {detection.false_alarms_confirmed: [1, null]}
    at_most: 0.4
  - name: the confirmed alarms' covariance is consistent (NEES within the chi2(2) 99 % point)
    when: {consistency.nees_mean: [null, 9.21]}
    at_least: 0.75
quick:
  mission: {search_area_m: [160, 240, 170, 230], spacing_m: 10}
