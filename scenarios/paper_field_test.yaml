# The paper's field experiment (section 4): a 400 m square with a 1 m grid, one searcher
# (MARVIN) with the UV fire sensor, one confirmer (HELIV) with the IR camera, one real fire of
# shrub size and one UV false-alarm source (arcing insulators on a power-line pole).
name: paper_field_test
description: >
  The paper's experiment. MARVIN sweeps the central 200 m x 200 m of a 400 m field with its UV
  fire sensor; the grid raises an alarm on the shrub fire and one on the arcing insulators;
  HELIV orbits each with its IR camera: the false alarm is discarded, the fire confirmed and
  localised to within 3 m.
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
  spacing_m: 20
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
expect:
  alarms_raised: [2, 2]
  detection.false_alarms_raised: [1, 1]
  detection.false_alarms_discarded: [1, 1]
  detection.missed_fires: [0, 0]
  detection.final_error_m: [0, 3]
quick:
  mission: {search_area_m: [130, 250, 150, 260], spacing_m: 22}
