name: hgvf_helix_jsbsim
description: >-
  A climbing helix for the HGVF on the Paparazzi-class airframe (11.5 m/s, JSBSim, 4 m/s
  wind from the west): centre (0, 0), radius 60 m, clockwise, climbing at 5 deg from 40 m
  through 3 full turns (to 139 m); a virtual waypoint splits the turn so that the end
  half-plane cannot fire early.  k_conv 0.1, k_circ 1, course gain 1; GVF at 60 Hz.
model: jsbsim
airframe: {airspeed_m_s: 11.5}
wind: {north_m_s: 0, east_m_s: 4}
initial_state: {north_m: -150, east_m: 0, altitude_m: 40, heading_deg: 90}
path:
  type: primitives
  segments:
    - {kind: helix, center_m: [0, 0], radius_m: 60, direction: 1, start_angle_deg: 180,
       start_altitude_m: 40, flight_path_deg: 5, turn_deg: 1080}
guidance: {law: hgvf, k_conv: 0.1, k_circ: 1.0, course_gain: 1.0}
sim: {duration_s: 130, seed: 0}
metrics: {steady_after_s: 40}
