name: seed000_sinusoid
description: >-
  Reproduces the flight test of the seed paper (Kapitanyuk et al. 2017, fixed frame):
  a Paparazzi-class fixed-wing (0.85 kg, 1.2 m span) at 11.5 m/s nominal airspeed in a
  4 m/s wind (here a crosswind from the west, east_m_s = 4), GVF at 60 Hz on the sinusoid
  phi(r) = r_x - A sin(omega r_y) with A = 50 m, omega = 0.0251 rad/m, frame origin
  p_T = [37.53, 73] m (north, east), alpha_T = -90 deg, at rest; k_n = 0.006,
  k_delta = 0.8, e = phi (psi identity).  The path then runs north-south,
  east = 73 - 50 sin(0.0251 (north - 37.53)); direction -1 travels it northwards.
  Starts at home (0, 0), heading North, 75 m west of the nearest point of the path,
  at 50 m, in light MIL-F-8785C turbulence (JSBSim; `--turbulence none` for steady wind); JSBSim Paparazzi-class model, JSBSim at 120 Hz (reduced-order RK4 at 60 Hz), 300 s.
model: jsbsim
airframe:
  airspeed_m_s: 11.5
initial_state:
  north_m: 0
  east_m: 0
  altitude_m: 50
  heading_deg: 0
wind:
  north_m_s: 0
  east_m_s: 4
  down_m_s: 0
  turbulence: {type: milspec, intensity: light}   # JSBSim's MIL-F-8785C model, W20 = 15 kt
path:
  type: sinusoid
  amplitude_m: 50
  omega_rad_m: 0.0251
  direction: -1
  altitude_m: 50
  frame:
    origin_m: [37.53, 73]
    velocity_m_s: [0, 0]
    rotation_deg: -90
guidance:
  law: gvf
  k_n: 0.006
  k_delta: 0.8
  psi: identity
  rate_hz: 60
sim:
  duration_s: 300
  physics_rate_hz: 60
  seed: 0
geofence: {radius_m: 4000, min_altitude_m: 10, max_altitude_m: 300}   # the path runs 2.5 km north
