name: pgvf_figure8_jsbsim
description: >-
  The singularity-free parametric GVF (Yao et al.) on a 3-D figure-8 that truly crosses
  itself: horizontal (150 sin w, 60 sin 2w) m around home, altitude 70 + 8 cos 2w m, so both
  passes meet at the same point (0, 0, 78 m) from different directions.  The 2-D implicit
  field is singular there (figure8_wind); this field is not.  Paparazzi-class airframe
  (11.5 m/s, JSBSim, 4 m/s wind from the west); L 0.1, beta 0.01, k scaled to the curve,
  k_psi 1; GVF at 60 Hz.
model: jsbsim
airframe: {airspeed_m_s: 11.5}
wind: {north_m_s: 0, east_m_s: 4}
initial_state: {north_m: -200, east_m: -50, altitude_m: 60, heading_deg: 0}
path:
  type: parametric
  curve: {type: figure8_3d, center_ned_m: [0, 0, -70], half_length_m: 150, half_width_m: 60,
          altitude_amplitude_m: 8}
guidance: {law: pgvf}
sim: {duration_s: 300, seed: 0}
