name: pgvf_trefoil_reduced
description: >-
  The singularity-free parametric GVF on a trefoil knot (scale 100 m, altitude 80 +- 20 m)
  on the reduced-order model at 11.5 m/s in a 3 m/s wind from the south; L 0.1, beta 0.01,
  k scaled to the curve, k_psi 1; GVF at 60 Hz.
model: reduced
airframe: {airspeed_m_s: 11.5}
wind: {north_m_s: 3, east_m_s: 0}
initial_state: {north_m: -250, east_m: 0, altitude_m: 80, heading_deg: 0}
path:
  type: parametric
  curve: {type: trefoil3d, center_ned_m: [0, 0, -80], scale_m: 100, altitude_amplitude_m: 20}
guidance: {law: pgvf}
sim: {duration_s: 300, physics_rate_hz: 60, seed: 0}
