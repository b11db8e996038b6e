name: hgvf_s1_line
description: >-
  Zhao et al. (HGVF) scenario 1 at the paper's setup: a straight line reached from a pose
  with large heading and altitude offsets.  The line runs north from w_init = (0, 0) at 100 m
  to w_end = (4000, 0) at 366 m (3.8 deg climb).  The aircraft starts 800 m east of it and
  600 m short of the start, at 300 m, heading south (180 deg off the line's course): a
  Dubins-airplane guidance path takes it to w_init.  Reduced-order autopilot model at
  Va = 50 m/s; guidance, path manager and model at 10 Hz (physics RK4 50 Hz);
  gamma_c within +-28.65 deg, phi_c within +-45 deg; K_P_phi 8, K_D_phi 5, K_gamma 2,
  K_psi 1; k_circ 1 as in the paper, k_conv 0.01 (see docs/hgvf.md: the paper's 0.1 on these
  metre-scaled surfaces turns the field faster than a 50 m/s aircraft can and limit-cycles).  No wind.
model: reduced
airframe:
  airspeed_m_s: 50
  roll_limit_deg: 45
  flight_path_limit_deg: 28.65
  roll_rate_limit_deg_s: 90
  roll_kp: 8.0
  roll_kd: 5.0
  flight_path_gain_1_s: 2.0
initial_state: {north_m: -600, east_m: 800, altitude_m: 300, heading_deg: 180}
path:
  type: waypoints
  waypoints_m: [[0, 0, 100], [4000, 0, 366]]
  headings_deg: [0, 0]
  turn_radius_m: 400           # 1.6 R_min (bank 32 deg): room for the course loop
  guidance_path: true
guidance: {law: hgvf, k_conv: 0.01, k_circ: 1.0, course_gain: 1.0, rate_hz: 10}
sim: {duration_s: 160, physics_rate_hz: 50, seed: 0}
geofence: {radius_m: 10000, min_altitude_m: 10, max_altitude_m: 1000}
