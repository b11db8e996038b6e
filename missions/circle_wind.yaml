name: circle_wind
description: >-
  Circle of radius 80 m centred on home, flown counter-clockwise seen from above (direction 1) at 50 m and 11.5 m/s
  in a 4 m/s wind from the west (east_m_s = 4) on the JSBSim Paparazzi-class model.  phi is scaled to
  the signed distance near the circle, so k_n = 0.025 1/m (k_delta = 1.0).  Starts 200 m
  south of the centre heading East; GVF at 60 Hz, JSBSim at 120 Hz (reduced-order RK4 at 60 Hz), 240 s (about 5 laps).
model: jsbsim
initial_state: {north_m: -200, east_m: 0, altitude_m: 50, heading_deg: 90}
wind: {north_m_s: 0, east_m_s: 4}
path:
  type: circle
  center_m: [0, 0]
  radius_m: 80
  direction: 1
  altitude_m: 50
guidance: {law: gvf, k_n: 0.025, k_delta: 1.0, rate_hz: 60}
sim: {duration_s: 240, physics_rate_hz: 60, seed: 0}
