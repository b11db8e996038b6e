name: hgvf_holding_jsbsim
description: >-
  HGVF scenario 3 scaled to the Paparazzi-class airframe (11.5 m/s, JSBSim, 4 m/s wind from
  the west): a holding pattern at the fix (0, 0), legs 300 m north-south, right turns of
  radius 60 m, at 60 m, closed.  k_conv 0.1, k_circ 1, course gain 1; GVF at 60 Hz.
model: jsbsim
airframe: {airspeed_m_s: 11.5}
wind: {north_m_s: 0, east_m_s: 4}
initial_state: {north_m: -80, east_m: -60, altitude_m: 75, heading_deg: 90}
path:
  type: primitives
  closed: true
  segments:
    - {kind: line, start_m: [0, 0, 60], course_deg: 0, length_m: 300}
    - {kind: helix, center_m: [300, 60], radius_m: 60, direction: 1, start_angle_deg: -90,
       start_altitude_m: 60, turn_deg: 180}
    - {kind: line, start_m: [300, 120, 60], course_deg: 180, length_m: 300}
    - {kind: helix, center_m: [0, 60], radius_m: 60, direction: 1, start_angle_deg: 90,
       start_altitude_m: 60, turn_deg: 180}
guidance: {law: hgvf, k_conv: 0.1, k_circ: 1.0, course_gain: 1.0}
sim: {duration_s: 300, seed: 0}
