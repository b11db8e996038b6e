name: ellipse_wind
description: >-
  Ellipse centred on home with semi-axes 120 m and 60 m, major axis rotated 30 deg clockwise
  from North, flown at 50 m and 11.5 m/s in a 3 m/s wind from the north (north_m_s = -3) on
  the JSBSim Paparazzi-class model.  phi is metre-scaled ((u^2/a^2 + v^2/b^2 - 1)(a + b)/4), so
  k_n = 0.02 1/m, k_delta = 1.0; smallest radius of curvature b^2/a = 30 m.  Starts 200 m
  west of the centre heading North; GVF at 60 Hz, JSBSim at 120 Hz (reduced-order RK4 at 60 Hz), 240 s.
model: jsbsim
initial_state: {north_m: 0, east_m: -200, altitude_m: 50, heading_deg: 0}
wind: {north_m_s: -3, east_m_s: 0}
path:
  type: ellipse
  center_m: [0, 0]
  semi_major_m: 120
  semi_minor_m: 60
  rotation_deg: 30
  altitude_m: 50
guidance: {law: gvf, k_n: 0.02, k_delta: 1.0, rate_hz: 60}
sim: {duration_s: 240, physics_rate_hz: 60, seed: 0}
