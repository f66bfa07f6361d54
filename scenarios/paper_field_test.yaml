# The paper's field experiment (section 4): a 400 m square with a 1 m grid, one searcher
# (MARVIN) with the UV fire sensor, one confirmer (HELIV) with the IR camera, one real fire of
# shrub size and one UV false-alarm source (arcing insulators on a power-line pole).
name: paper_field_test
description: >
  The paper's experiment. MARVIN sweeps the central 200 m x 200 m of a 400 m field with its UV
  fire sensor on 10 m lines; the grid raises an alarm on the shrub fire and, in about two
  seeds of three, one on the intermittently arcing insulators; HELIV orbits each with its IR
  camera: the false alarm is discarded, the fire confirmed and localised to within 3 m.
seed: 0
duration_s: 900
world:
  terrain: {source: fractal, size_m: 400, resolution_m: 2, relief_m: 15, roughness: 0.3}
  fires:
    - {id: shrub, position_m: [230, 175], diameter_m: 2.0}
  distractors:
    # a power-line pole with three arcing insulators (each arcs 30 % of the time, seeded)
    - {id: insulator_a, kind: electric_arc, position_m: [146, 250]}
    - {id: insulator_b, kind: electric_arc, position_m: [150, 250]}
    - {id: insulator_c, kind: electric_arc, position_m: [154, 250]}
  wind_m_s: [2.0, 1.0]
fleet:
  - name: marvin
    kind: marvin
    role: searcher
    start_m: [100, 90, 10]
    sensors:
      uv: {rate_hz: 1.0}
  - name: heliv
    kind: heliv
    role: confirmer
    start_m: [80, 80, 10]
    sensors:
      ir: {rate_hz: 1.0, width_px: 320, height_px: 240, hfov_deg: 45, supersample: 2}
mission:
  search_area_m: [100, 300, 100, 300]
  spacing_m: 10
  altitude_agl_m: 30
  speed_m_s: 8
  dispatch: {policy: oldest, orbit_radius_m: 30, orbit_altitude_m: 60, orbit_speed_m_s: 5}
network: {latency_s: 0.1, jitter_s: 0.02, loss: 0.0}
fuser:
  resolution_m: 1.0
  prior: 0.01
  alarm_threshold: 0.5
  alarm_period_s: 5.0
  confirm_probability: 0.95
# Every run: the fire confirmed within 3 m, no false alarm confirmed or left pending. Whether
# the arcs raise an alarm at all depends on the seed (they arc in 30 % of 2 s slots, so a pass
# over them sees a mix of detections and misses): that, and the rest, are claims over seeds.
expect:
  detection.missed_fires: [0, 0]
  detection.false_alarms_confirmed: [0, 0]
  detection.false_alarms_pending: [0, 0]
  detection.final_error_m: [0, 3]
# Claims over seeds (firebench verify; measured rates in README). The fire is confirmed in
# 19 of 20 quick seeds and 28 of 30 full ones: in the others (quick seed 4, full seeds 21
# and 22) a heading bias of HELIV's lasting the whole orbit (seed 4: 2.5 deg, 2.4 sigma)
# shifts the 2 m fire's IR evidence by ~2 m, and the frames, which the grid takes as
# independent (the paper's assumption) while their pose errors are not, erase the confirmed
# alarm: an open defect. The NEES claim counts those runs against it (no alarm, no NEES)
# and full seed 24 too (NEES 14.9 at 2.3 m: the same bias, the alarm kept): 27 of 30, whose
# Wilson interval's lower end, 0.744, is what 30 full seeds demonstrate (0.7).
claims:
  - name: the fire is confirmed
    when: {detection.missed_fires: [0, 0]}
    at_least: 0.75
  - name: the fire is localised within 3 m
    when: {detection.final_error_m: [null, 3]}
    at_least: 0.75
  - name: a false alarm is confirmed
    when: {detection.false_alarms_confirmed: [1, null]}
    at_most: 0.2
  - name: a false alarm is left pending
    when: {detection.false_alarms_pending: [1, null]}
    at_most: 0.2
  - name: the arcs raise a false alarm
    when: {detection.false_alarms_raised: [1, null]}
    at_least: 0.4
  - name: the fire's covariance is consistent (NEES within the chi2(2) 99 % point)
    when: {consistency.nees_mean: [null, 9.21]}
    at_least: 0.7
quick:
  mission: {search_area_m: [130, 250, 150, 260], spacing_m: 10}
