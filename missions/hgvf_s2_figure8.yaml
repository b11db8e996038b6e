name: hgvf_s2_figure8
description: >-
  Zhao et al. (HGVF) scenario 2 at the paper's setup: a figure-8 through eight waypoints at
  200 m (crossing at home twice), joined by Dubins-airplane paths with the headings chosen by
  the planner, closed (it loops).  Lobes 1000 m north and south of home, 1000 m wide.
  Reduced-order model at Va = 50 m/s, 10 Hz, gamma_c +-28.65 deg, phi_c +-45 deg,
  K_P_phi 8, K_D_phi 5, K_gamma 2, K_psi 1, k_circ 1, k_conv 0.01 (docs/hgvf.md); Dubins turn radius
  400 m = 1.6 R_min (R_min = Va^2/(g tan 45 deg) = 255 m), which leaves the course loop room
  below the roll limit.  Starts 500 m west of home heading north.  No wind.
model: reduced
airframe:
  airspeed_m_s: 50
  roll_limit_deg: 45
  flight_path_limit_deg: 28.65
  roll_rate_limit_deg_s: 90
  roll_kp: 8.0
  roll_kd: 5.0
  flight_path_gain_1_s: 2.0
initial_state: {north_m: 0, east_m: -500, altitude_m: 200, heading_deg: 0}
path:
  type: waypoints
  waypoints_m: [[0, 0, 200], [1000, 1000, 200], [2000, 0, 200], [1000, -1000, 200],
                [0, 0, 200], [-1000, 1000, 200], [-2000, 0, 200], [-1000, -1000, 200]]
  closed: true
  turn_radius_m: 400           # 1.6 R_min (bank 32 deg): room for the course loop
  guidance_path: true
guidance: {law: hgvf, k_conv: 0.01, k_circ: 1.0, course_gain: 1.0, rate_hz: 10}
sim: {duration_s: 400, physics_rate_hz: 50, seed: 0}
geofence: {radius_m: 10000, min_altitude_m: 10, max_altitude_m: 1000}
