# A wind-driven spreading fire: the cellular automaton spreads it downwind (0.03 m/s on flat
# ground, faster with the 4 m/s wind and upslope), and the fuser's transition model (eq. 5)
# predicts the spread between readings. The confirmer keeps monitoring it.
name: spreading_fire
description: >
  Wind-driven spreading fire. A 3 m fire ignites at t = 0 and spreads with a 4 m/s westerly;
  the fuser predicts with its transition model between readings and the confirmer monitors
  the fire. Expected: confirmed, its alarm within 6 m of the burning centre, the final grid
  ranking burning cells above the rest (AUROC >= 0.8).
seed: 4
duration_s: 700
world:
  terrain: {source: fractal, size_m: 400, resolution_m: 2, relief_m: 8, roughness: 0.3}
  fires:
    # the seed's land cover may put water or bare soil at (190, 200) (4 of seeds 0-19): the
    # ignition then moves to the nearest ground with fuel, at most 30 m away
    - {id: grass, position_m: [190, 200], diameter_m: 3.0, spread: true, fuel_search_m: 30}
  wind_m_s: [4.0, 0.5]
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
  dispatch: {orbit_radius_m: 30, orbit_altitude_m: 60, orbit_speed_m_s: 5, turns: 2}
fuser:
  resolution_m: 1.0
  prior: 0.01
  alarm_period_s: 5.0
  spread: {rate_of_spread_m_s: 0.03}
expect:
  detection.missed_fires: [0, 0]
  detection.final_error_m: [0, 6]
  grid.auroc: [0.8, null]
# Localisation and NEES at the rates 30 full seeds support (25/30 and 26/30; 20/20 quick).
# In full seeds 14, 15, 17 and 21 the front grows into a ring 30-60 m across that breaks into
# several alarm regions, two or three of them confirmed: each lies on the front (within 7.5 m
# of its burning cells, so a true alarm), but 14-37 m from the fire's centre, against which
# the error and NEES of a point fire are measured (eq. 16 gives each region one position).
# In seed 12 the one alarm ends 9.8 m behind the head of a long, narrow fire.
claims:
  - name: the fire is confirmed
    when: {detection.missed_fires: [0, 0]}
    at_least: 0.8
  - name: the fire is localised within 6 m
    when: {detection.final_error_m: [null, 6]}
    at_least: 0.65
  - name: a false alarm is confirmed
    when: {detection.false_alarms_confirmed: [1, null]}
    at_most: 0.2
  - name: the confirmed alarms' covariance is consistent (NEES within the chi2(2) 99 % point)
    when: {consistency.nees_mean: [null, 9.21]}
    at_least: 0.7
  - name: the final grid ranks burning cells above the rest (AUROC >= 0.8)
    when: {grid.auroc: [0.8, null]}
    at_least: 0.75
quick:
  mission: {search_area_m: [160, 240, 170, 230], spacing_m: 10}
