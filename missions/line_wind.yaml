name: line_wind
description: >-
  Straight line through home at 45 deg (towards North-East), flown at 50 m and 11.5 m/s in a
  4 m/s crosswind blowing towards the South-East (north_m_s = -2.828, east_m_s = 2.828),
  JSBSim Paparazzi-class model.  Starts 60 m to the right of the line at (-42.43, 42.43) m heading
  North; phi is the signed distance, k_n = 0.02 1/m, k_delta = 1.0; GVF at 60 Hz, physics
  at 60 Hz, 180 s.
model: jsbsim
initial_state: {north_m: -42.43, east_m: 42.43, altitude_m: 50, heading_deg: 0}
wind: {north_m_s: -2.828, east_m_s: 2.828}
path:
  type: line
  point_m: [0, 0]
  angle_deg: 45
  altitude_m: 50
guidance: {law: gvf, k_n: 0.02, k_delta: 1.0, rate_hz: 60}
sim: {duration_s: 180, physics_rate_hz: 60, seed: 0}
geofence: {radius_m: 3000, min_altitude_m: 10, max_altitude_m: 300}   # the line runs 2 km out
