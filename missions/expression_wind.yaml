name: expression_wind
description: >-
  A user expression: the rounded square (superellipse of degree 4) 25 ((x/100)^4 + (y/100)^4 - 1),
  half-size 100 m, centred on home, flown at 50 m and 11.5 m/s in a 3 m/s wind from the
  south (north_m_s = 3), JSBSim Paparazzi-class model.  The factor 25 scales phi to metres:
  |grad phi| = 1 on the flat sides and 0.84 at the rounded corners (smallest radius of
  curvature about 40 m), so k_n = 0.02 1/m as for the metre-scaled paths, k_delta = 1.0.
  Starts 200 m south of home heading East; GVF at 60 Hz, JSBSim at 120 Hz (reduced-order RK4 at 60 Hz), 240 s.
model: jsbsim
initial_state: {north_m: -200, east_m: 0, altitude_m: 50, heading_deg: 90}
wind: {north_m_s: 3, east_m_s: 0}
path:
  type: expression
  expression: "25*((x/100)**4 + (y/100)**4 - 1)"
  altitude_m: 50
guidance: {law: gvf, k_n: 0.02, k_delta: 1.0, rate_hz: 60}
sim: {duration_s: 240, physics_rate_hz: 60, seed: 0}
