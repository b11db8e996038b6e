name: hgvf_figure8_jsbsim
description: >-
  HGVF scenario 2 scaled to the Paparazzi-class airframe (11.5 m/s, JSBSim, 4 m/s wind from
  the west): a closed figure-8 through eight waypoints at 60 m (lobes 300 m north and south
  of home, 300 m wide), Dubins-airplane joins with turn radius 50 m, headings chosen by the
  planner.  k_conv 0.1, k_circ 1, course gain 1; GVF at 60 Hz.
model: jsbsim
airframe: {airspeed_m_s: 11.5}
wind: {north_m_s: 0, east_m_s: 4}
initial_state: {north_m: 0, east_m: -100, altitude_m: 60, heading_deg: 0}
path:
  type: waypoints
  waypoints_m: [[0, 0, 60], [150, 150, 60], [300, 0, 60], [150, -150, 60],
                [0, 0, 60], [-150, 150, 60], [-300, 0, 60], [-150, -150, 60]]
  closed: true
  turn_radius_m: 50
guidance: {law: hgvf, k_conv: 0.1, k_circ: 1.0, course_gain: 1.0}
sim: {duration_s: 300, seed: 0}
