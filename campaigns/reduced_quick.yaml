# A fast campaign for tests and benchmarks: the GVF on the circle and the line, reduced-order
# model, 120 s, in 0-6 m/s wind from any direction with light or no turbulence.
name: reduced_quick
description: >-
  GVF on circle_wind and line_wind, reduced-order model, 120 s, 20 samples of the mean wind
  (0-6 m/s from any direction), turbulence none or light, start offsets of +-20 m.
seed: 1
runs: 20
missions: [circle_wind, line_wind]
laws:
  - {law: gvf}
models: [reduced]
duration_s: 120
conditions:
  wind_speed_m_s: {uniform: [0, 6]}
  wind_from_deg: {uniform: [0, 360]}
  turbulence: {choice: [none, light]}
  initial_north_offset_m: {uniform: [-20, 20]}
  initial_east_offset_m: {uniform: [-20, 20]}
