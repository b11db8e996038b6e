name: frenet_serret_lissajous
description: >-
  Satici et al.'s Lissajous test curve (amplitudes 1000 and 500 mm, frequencies 1 and 2,
  phases pi/2 and 0) scaled by 250 to the airframe: amplitudes 250 m north and 125 m east,
  tightest radius of curvature 52 m (the lab curve's 0.209 m x 250; the minimum turn radius
  at 11.5 m/s and 45 deg of roll is 13.5 m, and a 15.5 m/s ground speed down-wind needs
  24.5 m), one lap 1524 m.  Flown at 60 m altitude on the reduced-order model at 11.5 m/s in a
  4 m/s wind from the west, from the paper's start scaled the same way (1.524 m south and west
  of the curve's origin -> 381 m), with the Frenet-Serret virtual-target law at its defaults.
model: reduced
airframe: {airspeed_m_s: 11.5}
wind: {north_m_s: 0, east_m_s: 4}
initial_state: {north_m: -381, east_m: -381, altitude_m: 60, heading_deg: 0}
path:
  type: parametric
  curve: {type: lissajous3d, center_ned_m: [0, 0, -60], amplitudes_m: [250, 125, 0], frequencies: [1, 2, 0],
          phases_deg: [0, -90, 0]}
guidance: {law: frenet_serret}
sim: {duration_s: 300, physics_rate_hz: 60, seed: 0}
