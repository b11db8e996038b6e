name: figure8_wind
description: >-
  Figure-8 (lemniscate of Gerono) centred on home, half-length 150 m along North and
  half-width 60 m across, flown at 50 m and 11.5 m/s in a 3 m/s wind from the west
  (east_m_s = 3), JSBSim Paparazzi-class model.  phi is scaled by 1/(2 W) (|grad phi| ~ 1 at the
  lobes), k_n = 0.02 1/m, k_delta = 1.0.  The crossing at home is a singular point of the
  2-D field (grad phi = 0).  Starts 250 m south of home heading North; GVF at 60 Hz,
  JSBSim at 120 Hz (reduced-order RK4 at 60 Hz), 240 s.
model: jsbsim
initial_state: {north_m: -250, east_m: 0, altitude_m: 50, heading_deg: 0}
wind: {north_m_s: 0, east_m_s: 3}
path:
  type: figure8
  half_length_m: 150
  half_width_m: 60
  altitude_m: 50
guidance: {law: gvf, k_n: 0.02, k_delta: 1.0, rate_hz: 60}
sim: {duration_s: 240, physics_rate_hz: 60, seed: 0}
