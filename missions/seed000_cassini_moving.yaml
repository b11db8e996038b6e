name: seed000_cassini_moving
description: >-
  Reproduces the moving-path simulation of the seed paper (Kapitanyuk et al. 2017):
  unicycle with airspeed s = 1 m/s in a wind w = [0.5, 0] m/s (north, east), following the
  Cassini oval phi = (rx^2 + ry^2)^2 - 2c^2 (rx^2 - ry^2) - a^4 + c^4 with a = 1.1, c = 1.09
  (one loop, since a > c), attached to a frame with p_T(0) = [0, -0.5] m, v_T = [0, -0.2] m/s,
  alpha_T = 0; k_n = 1, k_delta = 10, e = phi.  Four runs from the paper's initial conditions
  (x = north, y = east, heading): a (-0.1, -0.1, -180 deg), b (1.0, 0.0, 30 deg),
  c (-2.0, 0.0, -60 deg), d (-0.5, -0.5, 30 deg).  Planar (altitude 0), 60 s.  The paper's simulation is
  continuous-time, so the law is sampled at 1 kHz here: with the command held between
  samples the residual |phi| scales with the sample time (measured: 7.5e-3 at 60 Hz,
  1.9e-3 at 240 Hz, 0.45e-3 at 1 kHz; the paper's criterion is convergence of e = phi to 0).  s = 1 > |w| + |v_T| = 0.7, as the law requires.
model: unicycle
airframe:
  airspeed_m_s: 1.0
initial_states:
  a: {north_m: -0.1, east_m: -0.1, altitude_m: 0, heading_deg: -180}
  b: {north_m: 1.0, east_m: 0.0, altitude_m: 0, heading_deg: 30}
  c: {north_m: -2.0, east_m: 0.0, altitude_m: 0, heading_deg: -60}
  d: {north_m: -0.5, east_m: -0.5, altitude_m: 0, heading_deg: 30}
wind:
  north_m_s: 0.5
  east_m_s: 0
path:
  type: cassini
  a_m: 1.1
  c_m: 1.09
  altitude_m: 0
  frame:
    origin_m: [0, -0.5]
    velocity_m_s: [0, -0.2]
    rotation_deg: 0
guidance:
  law: gvf
  k_n: 1
  k_delta: 10
  psi: identity
  rate_hz: 1000
sim:
  duration_s: 60
  physics_rate_hz: 1000
  seed: 0
