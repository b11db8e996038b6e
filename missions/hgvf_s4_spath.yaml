name: hgvf_s4_spath
description: >-
  Zhao et al. (HGVF) scenario 4 at the paper's setup: an S-shaped path of three
  constant-curvature arcs at 200 m, start w_init = (0, 0) heading 0 deg (north), end
  w_end = (2800, 0) heading 0 deg: a right arc R 600 m through 90 deg, a left arc R 800 m
  through 180 deg (exactly at the 180 deg boundary of the virtual-waypoint rule), and a right arc R 600 m through 90 deg.  Open: the flight ends with status
  path_complete.  Reduced-order model at Va = 50 m/s, 10 Hz, gamma_c +-28.65 deg,
  phi_c +-45 deg, K_P_phi 8, K_D_phi 5, K_gamma 2, K_psi 1, k_circ 1, k_conv 0.01 (docs/hgvf.md).
  Starts 300 m south of w_init and 200 m west, 50 m above the path, heading north.  No wind.
model: reduced
airframe:
  airspeed_m_s: 50
  roll_limit_deg: 45
  flight_path_limit_deg: 28.65
  roll_rate_limit_deg_s: 90
  roll_kp: 8.0
  roll_kd: 5.0
  flight_path_gain_1_s: 2.0
initial_state: {north_m: -300, east_m: -200, altitude_m: 250, heading_deg: 0}
path:
  type: primitives
  segments:
    - {kind: helix, center_m: [0, 600], radius_m: 600, direction: 1, start_angle_deg: -90,
       start_altitude_m: 200, turn_deg: 90}
    - {kind: helix, center_m: [1400, 600], radius_m: 800, direction: -1, start_angle_deg: 180,
       start_altitude_m: 200, turn_deg: 180}
    - {kind: helix, center_m: [2800, 600], radius_m: 600, direction: 1, start_angle_deg: 180,
       start_altitude_m: 200, turn_deg: 90}
guidance: {law: hgvf, k_conv: 0.01, k_circ: 1.0, course_gain: 1.0, rate_hz: 10}
sim: {duration_s: 200, physics_rate_hz: 50, seed: 0}
metrics: {steady_after_s: 40}
geofence: {radius_m: 10000, min_altitude_m: 10, max_altitude_m: 1000}
