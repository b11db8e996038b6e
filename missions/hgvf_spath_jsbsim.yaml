name: hgvf_spath_jsbsim
description: >-
  HGVF scenario 4 scaled to the Paparazzi-class airframe (11.5 m/s, JSBSim, 4 m/s wind from
  the west): an S of three arcs at 60 m from (0, 0) heading north to (280, 0) heading north:
  right R 60 m through 90 deg, left R 80 m through 180 deg, right R 60 m through 90 deg.
  Open: ends with status path_complete.  k_conv 0.1, k_circ 1, course gain 1; GVF at 60 Hz.
model: jsbsim
airframe: {airspeed_m_s: 11.5}
wind: {north_m_s: 0, east_m_s: 4}
initial_state: {north_m: -60, east_m: -20, altitude_m: 65, heading_deg: 0}
path:
  type: primitives
  segments:
    - {kind: helix, center_m: [0, 60], radius_m: 60, direction: 1, start_angle_deg: -90,
       start_altitude_m: 60, turn_deg: 90}
    - {kind: helix, center_m: [140, 60], radius_m: 80, direction: -1, start_angle_deg: 180,
       start_altitude_m: 60, turn_deg: 180}
    - {kind: helix, center_m: [280, 60], radius_m: 60, direction: 1, start_angle_deg: 180,
       start_altitude_m: 60, turn_deg: 90}
guidance: {law: hgvf, k_conv: 0.1, k_circ: 1.0, course_gain: 1.0}
sim: {duration_s: 80, seed: 0}
metrics: {steady_after_s: 15}
