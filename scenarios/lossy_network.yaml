# A lossy network: 30 % of the messages lost, 0.8 s latency with 0.3 s jitter. Lost readings
# are simply never applied; late ones are reordered by time stamp. The mission must still
# confirm the fire.
name: lossy_network
description: >
  Lossy network. 30 % of the readings are lost on the way to the fuser, the others arrive
  0.8 +- 0.3 s late and out of order. Expected: the fire still confirmed within 3 m, and the
  measured loss rate within 0.2-0.4.
seed: 7
duration_s: 700
world:
  terrain: {source: fractal, size_m: 400, resolution_m: 2, relief_m: 12, roughness: 0.3}
  fires:
    - {id: shrub, position_m: [195, 210], diameter_m: 2.0}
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
network: {latency_s: 0.8, jitter_s: 0.3, loss: 0.3}
fuser: {resolution_m: 1.0, prior: 0.01, alarm_period_s: 5.0}
expect:
  detection.missed_fires: [0, 0]
  detection.final_error_m: [0, 3]
  network.loss_rate: [0.2, 0.4]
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
  - name: the confirmed alarms' covariance is consistent (NEES within the chi2(2) 99 % point)
    when: {consistency.nees_mean: [null, 9.21]}
    at_least: 0.75
  - name: the links lose 20-40 % of the messages
    when: {network.loss_rate: [0.2, 0.4]}
    at_least: 0.8
quick:
  mission: {search_area_m: [160, 240, 170, 230], spacing_m: 10}
