# Every law that flies 2-D paths, on the line, the circle and the seed's sinusoid, on JSBSim,
# in 0-9 m/s of mean wind from uniformly random directions with light to moderate MIL-F-8785C
# turbulence; 120 s flights (the second half is the steady window), 20 samples.  Laws that do
# not fly a sinusoid (l1, nonlinear_dubins, vector_field) are skipped there.
# Run: uavguide campaign campaigns/wind_sweep.yaml
name: wind_sweep
description: >-
  Every 2-D-capable law on line_wind, circle_wind and seed000_sinusoid, JSBSim, 120 s, mean wind
  0-9 m/s from a uniformly random direction, turbulence light or moderate; 20 samples.
seed: 9
runs: 20
missions: [line_wind, circle_wind, seed000_sinusoid]
laws:
  - {law: gvf}
  - {law: npfg}
  - {law: l1}
  - {law: vector_field}
  - {law: carrot}
  - {law: nonlinear_dubins}
  - {law: frenet_serret}
  - {law: bang_bang}
models: [jsbsim]
duration_s: 120
conditions:
  wind_speed_m_s: {uniform: [0, 9]}
  wind_from_deg: {uniform: [0, 360]}
  turbulence: {choice: [light, moderate]}
