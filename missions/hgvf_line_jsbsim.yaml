name: hgvf_line_jsbsim
description: >-
  HGVF scenario 1 scaled to the Paparazzi-class airframe (11.5 m/s, JSBSim, 4 m/s wind from
  the west): a line north from (0, 0) at 50 m to (600, 0) at 90 m (3.8 deg climb), reached
  through a Dubins-airplane guidance path (turn radius 50 m) from 120 m east, 100 m short,
  at 80 m, heading south.  k_conv 0.1, k_circ 1, course gain 1; GVF at 60 Hz.
model: jsbsim
airframe: {airspeed_m_s: 11.5}
wind: {north_m_s: 0, east_m_s: 4}
initial_state: {north_m: -100, east_m: 120, altitude_m: 80, heading_deg: 180}
path:
  type: waypoints
  waypoints_m: [[0, 0, 50], [600, 0, 90]]
  headings_deg: [0, 0]
  turn_radius_m: 50
guidance: {law: hgvf, k_conv: 0.1, k_circ: 1.0, course_gain: 1.0}
sim: {duration_s: 90, seed: 0}
