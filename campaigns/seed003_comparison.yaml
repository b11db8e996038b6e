# The comparison of seed 003 (Zhao et al., HGVF): HGVF against NPFG, VFG and the waypoint GVF
# (GVFSG) on the paper's four scenarios, reduced-order model at 50 m/s as the missions are,
# with the paper's gains k_conv 0.1 and k_circ 1 for the laws that take them (HGVF and the
# waypoint GVF; NPFG flies its own defaults, `uavguide laws`).  The paper's gains are read with
# the field's surfaces in seconds of flight (surface_units: seconds, docs/hgvf.md "Surface
# units"): in metres they limit-cycle at 50 m/s, which the hgvf_metres entry shows.  VFG (law vector_field) flies
# lines and orbits only, and the waypoint GVF waypoint paths only: a law that cannot fly a
# scenario is skipped and listed.  The missions fly in still air; each sample perturbs that
# a little: a 0-2 m/s wind from any direction, the start moved by up to 50 m and turned by up
# to 10 deg.  Run: uavguide campaign campaigns/seed003_comparison.yaml
name: seed003_comparison
description: >-
  Seed 003 comparison: HGVF, NPFG, VFG (vector_field) and the waypoint GVF (gvf_waypoints) on
  hgvf_s1_line, hgvf_s2_figure8, hgvf_s3_holding and hgvf_s4_spath (reduced-order, Va 50 m/s,
  10 Hz), paper gains k_conv 0.1, k_circ 1 on surfaces in seconds of flight (and, for the record,
  HGVF with the same gains on surfaces in metres); 20 samples of a light wind (0-2 m/s, any direction)
  and start offsets (+-50 m, +-10 deg) about each mission's still-air start.
seed: 3
runs: 20
missions: [hgvf_s1_line, hgvf_s2_figure8, hgvf_s3_holding, hgvf_s4_spath]
laws:
  - {law: hgvf, gains: {k_conv: 0.1, k_circ: 1.0, course_gain: 1.0, surface_units: seconds}}
  - {law: npfg}
  - {law: vector_field}
  - {law: gvf_waypoints, gains: {k_conv: 0.1, k_circ: 1.0, course_gain: 1.0, surface_units: seconds}}
  - {law: hgvf, label: hgvf_metres, gains: {k_conv: 0.1, k_circ: 1.0, course_gain: 1.0, surface_units: metres}}
models: [reduced]
conditions:
  wind_speed_m_s: {uniform: [0, 2]}
  wind_from_deg: {uniform: [0, 360]}
  initial_north_offset_m: {uniform: [-50, 50]}
  initial_east_offset_m: {uniform: [-50, 50]}
  heading_offset_deg: {uniform: [-10, 10]}
