name: pgvf_ellipse3d_jsbsim
description: >-
  The singularity-free parametric GVF (Yao et al.) on a tilted 3-D ellipse: centre home at
  70 m, semi-axes 150 m (rotated 30 deg from North) and 80 m, altitude varying +-15 m once
  per lap (a tilted plane), on the Paparazzi-class airframe (11.5 m/s, JSBSim, 4 m/s wind
  from the west).  Gains: L 0.1, beta 0.01, k scaled to the curve (approach distance 30 m),
  k_psi 1; GVF at 60 Hz.
model: jsbsim
airframe: {airspeed_m_s: 11.5}
wind: {north_m_s: 0, east_m_s: 4}
initial_state: {north_m: -200, east_m: 0, altitude_m: 60, heading_deg: 90}
path:
  type: parametric
  curve: {type: ellipse3d, center_ned_m: [0, 0, -70], a_m: 150, b_m: 80, rotation_deg: 30,
          altitude_amplitude_m: 15}
guidance: {law: pgvf}
sim: {duration_s: 240, seed: 0}
