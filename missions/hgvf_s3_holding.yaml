name: hgvf_s3_holding
description: >-
  Zhao et al. (HGVF) scenario 3 at the paper's setup: a holding pattern from the fix point
  w_fix = (0, 0) with X offset 3000 m (leg length, inbound/outbound north-south) and Y offset
  1200 m (right turns of radius 600 m): two straight legs and two half turns at 200 m,
  closed.  Reduced-order model at Va = 50 m/s, 10 Hz, gamma_c +-28.65 deg, phi_c +-45 deg,
  K_P_phi 8, K_D_phi 5, K_gamma 2, K_psi 1, k_circ 1, k_conv 0.01 (docs/hgvf.md).  Starts 800 m south-west
  of the fix at 300 m heading east.  No wind.
model: reduced
airframe:
  airspeed_m_s: 50
  roll_limit_deg: 45
  flight_path_limit_deg: 28.65
  roll_rate_limit_deg_s: 90
  roll_kp: 8.0
  roll_kd: 5.0
  flight_path_gain_1_s: 2.0
initial_state: {north_m: -600, east_m: -500, altitude_m: 300, heading_deg: 90}
path:
  type: primitives
  closed: true
  segments:
    - {kind: line, start_m: [0, 0, 200], course_deg: 0, length_m: 3000}
    - {kind: helix, center_m: [3000, 600], radius_m: 600, direction: 1, start_angle_deg: -90,
       start_altitude_m: 200, turn_deg: 180}
    - {kind: line, start_m: [3000, 1200, 200], course_deg: 180, length_m: 3000}
    - {kind: helix, center_m: [0, 600], radius_m: 600, direction: 1, start_angle_deg: 90,
       start_altitude_m: 200, turn_deg: 180}
guidance: {law: hgvf, k_conv: 0.01, k_circ: 1.0, course_gain: 1.0, rate_hz: 10}
sim: {duration_s: 400, physics_rate_hz: 50, seed: 0}
geofence: {radius_m: 10000, min_altitude_m: 10, max_altitude_m: 1000}
