#!/usr/bin/env python3
"""Mutation check: does the test suite catch plausible bugs in the code it guards?

Usage: python scripts/mutation_check.py [--list] [--only SUBSTRING] [--jobs N] [--timeout S]

Each entry of :data:`MUTATIONS` is one small, deliberate bug: a sign of a gain flipped, a
wind term dropped, a failsafe disabled, a unit conversion dropped, an off-by-one in a reader,
a plausibility check disabled.  It names a file, an exact snippet ``old`` that must occur
exactly once in that file, its replacement ``new``, and the few tests that should fail
because of it (chosen to run in seconds to about a minute; no long SITL flights).

How a run goes:

1. The repository's source (``uavguide/``, ``tests/``, ``aircraft/``, ``missions/``,
   ``scripts/``, ``pyproject.toml``; no ``.git``, ``runs/`` or caches) is copied once per job
   into a temporary folder.  ``uavguide.missions_data`` and ``uavguide.aircraft_data`` (the
   packaged ``missions/`` and ``aircraft/``) are linked inside the copy's package, so the
   copy imports nothing from an installed or editable ``uavguide``; this is verified before
   anything else (the run stops if ``uavguide`` resolves outside the copy).
2. Every ``old`` snippet is checked to occur exactly once, and every mutated file to still
   compile; then the union of the selected tests runs once on the unmutated copies and must
   pass.  Any failure here is an error of the mutation list (exit 2).
3. Each mutation is applied to a copy, ``python -m pytest -x -q -p no:cacheprovider <tests>``
   runs there (working directory and ``PYTHONPATH`` = the copy), and the file is restored.

Results:

* ``caught``: pytest exited 1 (tests failed): the suite notices the bug.
* ``caught (timeout)``: the tests ran past ``--timeout`` (default 300 s) and were stopped;
  counted as caught, but a test that hangs on a bug is a weak catch.
* ``SURVIVED``: pytest exited 0: the selected tests pass with the bug in place.  A survivor
  is a gap in the tests (or a selection that misses the test that would catch it).
* ``ERROR``: pytest exited 2, 3, 4 (usage, internal or collection error: the mutated code
  did not import, a node id is wrong), 5 (no tests collected), was killed by a signal, or
  passed with every selected test skipped: the mutation list needs fixing, this says
  nothing about the tests.

Progress goes to stderr, one line per finished mutation; the Markdown table of results and
a summary line go to stdout.  Exit status: 0 when every mutation is caught, 1 when any
survives or errors, 2 when the set-up fails (a snippet, the copy, the unmutated tests).
"""

from __future__ import annotations

import argparse
import concurrent.futures
import os
import queue
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
#: what is copied: the tracked source of the project
COPIED_DIRS = ("uavguide", "tests", "aircraft", "missions", "scripts")
COPIED_FILES = ("pyproject.toml",)
IGNORED = shutil.ignore_patterns("__pycache__", "*.pyc", ".pytest_cache", ".hypothesis", "runs",
                                 "*.egg-info", ".git")
#: packaged data folders: package name inside uavguide -> folder of the repository
DATA_PACKAGES = {"missions_data": "missions", "aircraft_data": "aircraft"}
DEFAULT_TIMEOUT_S = 300.0

CAUGHT, CAUGHT_TIMEOUT, SURVIVED, ERROR = "caught", "caught (timeout)", "SURVIVED", "ERROR"


@dataclass(frozen=True)
class Mutation:
    """One deliberate bug: replace ``old`` (exactly once in ``file``) by ``new``."""

    name: str                  # short, unique
    area: str                  # guidance, models, metrics, link, log, mission
    file: str                  # relative to the repository root
    old: str
    new: str
    tests: tuple[str, ...]     # test files or node ids (relative to the repository root)
    bug: str = ""              # what the mutation does, in words


@dataclass
class Result:
    """The outcome of one mutation (CAUGHT, CAUGHT_TIMEOUT, SURVIVED or ERROR)."""

    mutation: Mutation
    outcome: str
    seconds: float
    detail: str = ""


def _m(name: str, area: str, file: str, old: str, new: str, tests: str | tuple[str, ...], bug: str) -> Mutation:
    return Mutation(name, area, file, old, new, (tests,) if isinstance(tests, str) else tuple(tests), bug)


T = "tests/"
GVF, HGVF, PGVF, CMDS = "uavguide/guidance/gvf.py", "uavguide/guidance/hgvf.py", "uavguide/guidance/pgvf.py", \
    "uavguide/commands.py"
REDUCED, JSB, JSB_AP, WIND = "uavguide/sim/reduced.py", "uavguide/sim/jsbsim_model.py", \
    "uavguide/sim/jsbsim_autopilot.py", "uavguide/sim/wind.py"
METRICS = "uavguide/metrics.py"
DAEMON, SUPER, TELEM, PROTO, CONN = "uavguide/link/companion.py", "uavguide/link/supervisor.py", "uavguide/link/telemetry.py", "uavguide/link/protocol.py", \
    "uavguide/link/connection.py"
MCAP = "uavguide/log/mcap_log.py"
ROT = "uavguide/geometry/rotations.py"
SCHEMA, CHECKS, BUILD = "uavguide/mission/schema.py", "uavguide/mission/checks.py", "uavguide/laws/hgvf.py"

MUTATIONS: tuple[Mutation, ...] = (
    # ------------------------------------------------------------------------- guidance
    _m("gvf-kn-sign", "guidance", GVF,
       "        # tau = d E n,  E (a, b) = (b, -a);  (11)\n        kne = g.k_n * e\n",
       "        # tau = d E n,  E (a, b) = (b, -a);  (11)\n        kne = -g.k_n * e\n",
       T + "core/test_gvf.py::test_the_flown_field_points_towards_the_path_and_along_it_on_the_path",
       "GvfLaw.field: the convergence gain k_n enters with the wrong sign (the field points away)"),
    _m("gvf-eq18-wind-correction-dropped", "guidance", GVF,
       "u = u_star * rspeed / denom", "u = u_star",
       T + "core/test_gvf.py::test_course_and_heading_rate_match_the_paper_computed_independently",
       "eq. 18: the course rate is used as the heading rate (no |r_dot| / (s m_r.m) in wind)"),
    _m("gvf-course-error-sign", "guidance", GVF,
       "u_star = omega_d - g.k_delta * delta", "u_star = omega_d + g.k_delta * delta",
       T + "core/test_gvf.py::test_cassini_moving_frame_converges_from_all_four_initial_conditions",
       "eq. 22: the course-error feedback -k_delta delta has its sign flipped"),
    _m("hgvf-wind-conversion-dropped", "guidance", CMDS,
       "rate = course_rate_rad_s * ground_speed_m_s / denom", "rate = course_rate_rad_s",
       (T + "core/test_hgvf.py::test_heading_rate_turns_the_ground_course_at_the_commanded_course_rate",
        T + "sim/test_scenarios3d.py::test_jsbsim_helix_radius_and_pitch_from_closed_forms"),
       "HGVF (and the vector field and carrot, which share commands.heading_rate_for_course_rate): the "
       "wind conversion V_g / (V_a cos(chi - psi)) of the course rate is dropped"),
    _m("hgvf-course-feedback-sign", "guidance", HGVF,
       "course_err = wrap_pi(chi_c - chi)", "course_err = wrap_pi(chi - chi_c)",
       T + "core/test_hgvf.py::test_law_converges_to_line_from_large_offsets",
       "HGVF course loop: the error is actual minus commanded (positive feedback)"),
    _m("hgvf-flight-path-sign", "guidance", HGVF,
       "gamma_raw = -math.asin(clamp(float(f[2]) / fnorm, -1.0, 1.0))",
       "gamma_raw = math.asin(clamp(float(f[2]) / fnorm, -1.0, 1.0))",
       T + "core/test_hgvf.py::test_law_converges_to_line_from_large_offsets",
       "HGVF: the flight-path command from the field's *down* component without the NED sign"),
    _m("hgvf-circulation-sign-ignored", "guidance", HGVF,
       "kc = k_circ * lam * primitive.circulation_sign", "kc = k_circ * lam",
       T + "core/test_hgvf.py::test_field_tangent_on_curve_and_converging_off_it",
       "HGVF field: the primitive's circulation sign is ignored (some primitives flown backwards)"),
    _m("pgvf-beta-dropped-from-w-dot", "guidance", PGVF,
       "w_dot = beta * vg * chi[3] / h", "w_dot = vg * chi[3] / h",
       T + "core/test_pgvf.py::test_on_the_curve_the_field_is_tangent_and_w_keeps_pace",
       "PGVF: w_dot without the factor beta (the virtual point runs 1/beta too fast)"),
    _m("pgvf-climb-sign", "guidance", PGVF,
       "climb = -vg * chi[2] / h", "climb = vg * chi[2] / h",
       T + "core/test_pgvf.py::test_on_the_curve_the_field_is_tangent_and_w_keeps_pace",
       "PGVF: chi_3 (down) taken as the climb rate (NED sign dropped)"),
    _m("roll-from-heading-rate-airspeed-dropped", "guidance", CMDS,
       "raw = math.atan(heading_rate_rad_s * airspeed_m_s / G_M_S2)",
       "raw = math.atan(heading_rate_rad_s / G_M_S2)",
       T + "core/test_gvf.py::test_roll_command_is_the_coordinated_turn_and_is_limited",
       "coordinated turn: phi = atan(u / g) instead of atan(u Va / g)"),
    _m("altitude-loop-climb-rate-sign", "guidance", CMDS,
       "err = h_dot_dem - climb_rate_m_s", "err = h_dot_dem + climb_rate_m_s",
       T + "core/test_altitude.py::test_climb_rate_feedback_and_feed_forward",
       "altitude loop: the measured climb rate enters with the down-positive sign"),
    _m("altitude-loop-anti-windup-inverted", "guidance", CMDS,
       "if not saturated or (raw > 0.0) != (err > 0.0):", "if not saturated or (raw > 0.0) == (err > 0.0):",
       T + "core/test_altitude.py::test_integral_winds_up_only_when_it_helps",
       "altitude loop: the integral winds up exactly when saturated in the error's direction"),
    # --------------------------------------------------------------------------- models
    _m("jsbsim-east-wind-zero", "models", JSB,
       "        for node, v in zip(self._wind_nodes, self.wind_model.deterministic_ned(t_s, alt)):\n",
       "        wn, _we, wd = self.wind_model.deterministic_ned(t_s, alt)\n"
       "        for node, v in zip(self._wind_nodes, (wn, 0.0, wd)):\n",
       T + "sim/test_wind.py::test_felt_wind_equals_the_mission_wind[wind_ne1-jsbsim]",
       "JSBSim: the east component of the wind written to atmosphere/wind-east-fps is 0"),
    _m("jsbsim-ground-velocity-in-feet", "models", JSB,
       "vn() * FT, ve() * FT, vd() * FT,", "vn() * FT, ve(), vd() * FT,",
       T + "sim/test_wind.py::test_felt_wind_equals_the_mission_wind[wind_ne1-jsbsim]",
       "JSBSim state: the east ground velocity is reported in ft/s (FT conversion dropped)"),
    _m("jsbsim-autopilot-energy-controller-off", "models", JSB_AP,
       "    if thrust_norm_or_None is None:\n        fdm[THROTTLE_MODE] = 1.0\n",
       "    if thrust_norm_or_None is None:\n        fdm[THROTTLE_MODE] = 0.0\n",
       T + "sim/test_autopilot.py::test_trim_level_disengages_the_autopilot_and_it_holds_a_trim_made_in_a_crosswind",
       "autopilot: a command without thrust leaves the throttle in direct mode (no energy controller)"),
    _m("reduced-wind-dropped-from-position", "models", REDUCED,
       "wn, we, wd = self._wn, self._we, self._wd", "wn, we, wd = 0.0, 0.0, 0.0",
       T + "core/test_gvf.py::test_excess_headwind_still_corrects_the_cross_track_offset[reduced]",
       "reduced model: the wind is left out of the position integration (still in the state's velocity)"),
    _m("reduced-yaw-rate-sin", "models", REDUCED,
       "yaw_rate = G_M_S2 * math.tan(phi) /", "yaw_rate = G_M_S2 * math.sin(phi) /",
       T + "sim/test_models.py::test_coordinated_turn_radius",
       "reduced model: the reported yaw rate uses g sin(phi) / Va instead of g tan(phi) / Va"),
    _m("dryden-scale-length-in-feet", "models", WIND,
       "return sigma_w / k ** 0.4, sigma_w, h / k ** 1.2 * FT, h * FT",
       "return sigma_w / k ** 0.4, sigma_w, h / k ** 1.2, h * FT",
       T + "sim/test_wind.py::test_dryden_turbulence_has_the_milspec_intensities_and_correlation",
       "Dryden turbulence: the u/v scale length is left in feet (FT conversion dropped)"),
    _m("wind-estimate-east-bias-dropped", "models", WIND,
       "n, e, d = n + bn, e + be, d + bd", "n, e, d = n + bn, e, d + bd",
       T + "sim/test_wind.py::test_wind_estimates_noise_bias_and_lag",
       "wind estimate: the east bias is not added"),
    _m("wind-direction-turns-anticlockwise", "models", WIND,
       "n, e = c * n - s * e, s * n + c * e", "n, e = c * n + s * e, -s * n + c * e",
       T + "sim/test_wind.py::test_turning_wind_direction",
       "turning wind: the direction turns anticlockwise (rotation transposed)"),
    # -------------------------------------------------------------------------- metrics
    _m("cross-track-2d-scaled", "metrics", METRICS,
       "    out = _distance_path_frame(path, x, y, a, b, seg_max)\n",
       "    out = 0.7 * _distance_path_frame(path, x, y, a, b, seg_max)\n",
       T + "reports/test_metrics.py::test_2d_points_on_the_path_and_offsets_along_the_normal[expression_wind-60]",
       "cross_track_m: the numeric 2-D cross-track error (curves without an extent hint) is scaled by 0.7"),
    _m("cross-track-sinusoid-no-margin", "metrics", METRICS,
       "    step = 2.0 * half / (n - 2)\n    s = (py - half - step)[:, None]",
       "    step = 2.0 * half / n\n    s = (py - half)[:, None]",
       T + "reports/test_metrics.py::test_2d_sinusoid_closed_form_is_the_numeric_metric",
       "closed-form sinusoid: the search interval loses its cell beyond each end (a minimum beside a crest "
       "at the end is missed)"),
    _m("cross-track-closed-form-circle", "metrics", METRICS,
       "np.abs(np.hypot(x - curve.center_x_m, y - curve.center_y_m) - curve.radius_m)",
       "np.abs(np.hypot(x - curve.center_x_m, y - curve.center_y_m) - 0.99 * curve.radius_m)",
       T + "reports/test_metrics.py::test_2d_points_on_the_path_and_offsets_along_the_normal[circle_wind-60]",
       "closed-form cross-track: the circle's radius is 1 % short"),
    _m("cross-track-3d-zeros", "metrics", METRICS,
       "return dist, np.hypot(off[:, 0], off[:, 1]), -off[:, 2]", "return np.zeros(n), np.zeros(n), np.zeros(n)",
       T + "reports/test_metrics.py::test_3d_points_on_the_path_and_offsets_along_a_normal[hgvf_line_jsbsim]",
       "cross_track_3d: returns zeros (every flight looks perfect)"),
    _m("cross-track-3d-vertical-sign", "metrics", METRICS,
       "return dist, np.hypot(off[:, 0], off[:, 1]), -off[:, 2]", "return dist, np.hypot(off[:, 0], off[:, 1]), off[:, 2]",
       T + "reports/test_metrics.py::test_3d_points_on_the_path_and_offsets_along_a_normal[hgvf_line_jsbsim]",
       "cross_track_3d: the vertical part is positive *below* the path (NED sign dropped)"),
    _m("cross-track-moving-frame-frozen", "metrics", METRICS,
       "np.broadcast_arrays(*path.frame.to_path(north_m, east_m, t_s)))",
       "np.broadcast_arrays(*path.frame.to_path(north_m, east_m, 0.0)))",
       T + "reports/test_metrics.py::test_the_moving_frame_is_followed",
       "cross_track_m: a moving path frame is taken at t = 0 for every sample"),
    # ----------------------------------------------------------------------------- link
    _m("geofence-altitude-band-never-trips", "link", SUPER,
       "if band is not None and not (band[0] <= altitude_m <= band[1]):",
       "if band is not None and not (band[0] <= altitude_m or altitude_m <= band[1]):",
       T + "link/test_daemon.py::test_geofence_altitude_band_requests_rtl",
       "daemon geofence: the altitude band test uses 'or' (never outside the band)"),
    _m("disarm-does-not-end-guidance", "link", SUPER,
       "if self.in_control and (not armed or not guided) and self.passive_reason is None:",
       "if self.in_control and (not guided) and self.passive_reason is None:",
       T + "link/test_daemon.py::test_disarming_ends_guidance_for_good",
       "daemon: disarming while in control no longer ends guidance (only a mode change does)"),
    _m("link-back-retakes-control", "link", SUPER,
       "    def on_link_back(self) -> None:\n        self.resume_by_pilot_only = True\n",
       "    def on_link_back(self) -> None:\n        self.resume_by_pilot_only = False\n",
       T + "link/test_link_trust.py::test_a_link_that_comes_back_resumes_only_in_guided_and_ends_degraded",
       "LINK_LOST: when the link comes back the daemon asks for GUIDED itself again"),
    _m("home-limit-ignored", "link", SUPER,
       "if dist <= self.home_limit_m:", "if dist >= 0.0:",
       T + "link/test_supervisor.py::test_home_far_from_the_missions_is_refused",
       "HOME_MISMATCH: a vehicle home any distance from the mission's is accepted"),
    _m("vehicle-emergency-ignored", "link", SUPER,
       "if lost is not None and not self.end_now:", "if False and lost is not None and not self.end_now:",
       T + "link/test_supervisor.py::test_vehicle_emergency_ends_the_flight_at_once",
       "VEHICLE_EMERGENCY: a vehicle that reports EMERGENCY is commanded on"),
    _m("command-invalid-check-skipped", "link", DAEMON,
       "problem = P.command_problem(cmd, self.limits)", "problem = None",
       T + "link/test_daemon.py::test_broken_law_is_not_sent",
       "COMMAND_INVALID: the law's command is sent without the limit / finiteness check"),
    _m("telemetry-stale-needs-both-streams", "link", TELEM,
       "if dta > self.max_age_s or dtp > self.max_age_s:", "if dta > self.max_age_s and dtp > self.max_age_s:",
       (T + "link/test_daemon.py::test_decoder_propagates_and_goes_stale",
        T + "link/test_daemon.py::test_either_stream_alone_going_stale_makes_the_state_stale"),
       "TELEMETRY_STALE: a state is built while one of attitude / position is stale"),
    _m("telemetry-drift-dead-reckoning-snaps", "link", TELEM,
       "k = min(1.0, dt / DR_TIME_CONSTANT_S)", "k = 1.0",
       T + "link/test_link_trust.py::test_a_position_drifting_away_from_its_velocity_is_rejected",
       "plausibility: the dead-reckoned track is snapped to every accepted position (no time constant)"),
    _m("telemetry-velocity-gate-ignores-wind", "link", TELEM,
       "air = math.sqrt((vn - w[0]) ** 2 + (ve - w[1]) ** 2 + (vd - w[2]) ** 2)",
       "air = math.sqrt(vn ** 2 + ve ** 2 + vd ** 2)",
       (T + "link/test_link_trust.py::test_a_velocity_that_airspeed_and_wind_cannot_explain_is_rejected",
        T + "link/test_link_trust.py::test_the_velocity_gate_adds_the_wind"),
       "plausibility: the ground velocity is compared with the airspeed without the wind"),
    _m("telemetry-rate-gate-needs-all-axes", "link", TELEM,
       "if abs(wr) > MAX_BODY_RATE_RAD_S[0] or abs(wp) > MAX_BODY_RATE_RAD_S[1] or abs(wy) > MAX_BODY_RATE_RAD_S[2]:",
       "if abs(wr) > MAX_BODY_RATE_RAD_S[0] and abs(wp) > MAX_BODY_RATE_RAD_S[1] and abs(wy) > MAX_BODY_RATE_RAD_S[2]:",
       T + "link/test_link_trust.py::test_impossible_rates_and_attitude_jumps_are_rejected",
       "plausibility: body rates are implausible only when all three axes exceed their limit"),
    _m("telemetry-backward-clock-jump-missed", "link", TELEM,
       "            if ahead > CLOCK_JUMP_S + CLOCK_RATE_UNCERTAINTY * rate * elapsed \\\n"
       "                    or t < cast(float, self.vehicle_time_s) - CLOCK_JUMP_S:     # (set with _last_sync)\n",
       "            if ahead > CLOCK_JUMP_S + CLOCK_RATE_UNCERTAINTY * rate * elapsed:\n",
       (T + "link/test_link_trust.py::test_a_zero_stamp_is_not_a_reboot",
        T + "link/test_link_trust.py::test_a_real_reboot_is_adopted_only_when_consistent"),
       "clock rejection: a stamp far behind the vehicle clock is not seen as a clock jump (only ahead)"),
    _m("telemetry-wind-from-taken-as-to", "link", TELEM,
       "(-m.speed * math.cos(frm), -m.speed * math.sin(frm), -m.speed_z)",
       "(m.speed * math.cos(frm), m.speed * math.sin(frm), -m.speed_z)",
       T + "link/test_daemon.py::test_decoder_wind_from_direction_and_global_fallback",
       "WIND message: the direction the wind blows *from* is taken as the one it blows to"),
    _m("telemetry-global-velocity-in-cm-s", "link", TELEM,
       "vals = ned + (m.vx / 100.0, m.vy / 100.0, m.vz / 100.0)", "vals = ned + (m.vx, m.vy, m.vz)",
       T + "link/test_daemon.py::test_decoder_wind_from_direction_and_global_fallback",
       "GLOBAL_POSITION_INT: the velocity is left in cm/s"),
    _m("command-roll-limit-one-sided", "link", PROTO,
       "if abs(cmd.roll_rad) > limits.roll_limit_rad + 1e-9:", "if cmd.roll_rad > limits.roll_limit_rad + 1e-9:",
       T + "link/test_protocol.py::test_command_problems",
       "command limits: only a right bank beyond the roll limit is refused"),
    _m("quaternion-pitch-term-sign", "link", ROT,
       "            cr * sp * cy + sr * cp * sy,\n", "            cr * sp * cy - sr * cp * sy,\n",
       (T + "link/test_protocol.py::test_quaternion_round_trip", T + "link/test_protocol.py::test_known_quaternion"),
       "euler_to_quaternion: a sign error in the y component"),
    _m("source-filter-host-only", "link", CONN,
       "if self.locked is not None and addr != self.locked:",
       "if self.locked is not None and addr[0] != self.locked[0]:",
       T + "link/test_link_trust.py::test_a_udpout_link_hears_only_its_peer",
       "source filter: only the host is compared, any port of the vehicle's host is heard"),
    _m("signing-replay-same-timestamp", "link", CONN,
       "if timestamp <= last:", "if timestamp < last:",
       T + "link/test_signing.py::test_check_verifies_then_applies_the_timestamp_rules",
       "signing: a frame replayed with the same timestamp is accepted (off by one)"),
    # ------------------------------------------------------------------------------ log
    _m("log-negative-infinity-lost", "log", MCAP,
       "return _POS_INF_JSON if v > 0 else _NEG_INF_JSON", "return _POS_INF_JSON",
       T + "log/test_log.py::test_round_trip_file",
       "MCAP writer: -inf is written as +inf"),
    _m("log-null-read-as-zero", "log", MCAP,
       "math.nan if v is None else v", "0.0 if v is None else v",
       T + "log/test_log.py::test_round_trip_file",
       "MCAP reader: null (NaN) reads back as 0.0"),
    _m("log-recovered-run-completed", "log", MCAP,
       "rec.status = STATUS_LOG_CUT", 'rec.status = "completed"',
       T + "log/test_log_recovery.py::test_a_cut_log_recovers_every_complete_chunk_exactly",
       "recover: a run cut before its status record is reported completed"),
    # -------------------------------------------------------------------------- mission
    _m("mission-helices-20m-north", "mission", BUILD,
       "prims.append(Helix3D(seg.center_m, seg.radius_m, seg.direction,",
       "prims.append(Helix3D((seg.center_m[0] + 20.0, seg.center_m[1]), seg.radius_m, seg.direction,",
       (T + "core/test_hgvf.py::test_a_missions_primitives_join_end_to_start",
        T + "sim/test_scenarios3d.py::test_holding_pattern_radius_and_bank_from_closed_forms"),
       "primitives_for: every helix of a mission is built 20 m north of its centre"),
    _m("l1-gain-half", "guidance", "uavguide/guidance/l1.py",
       "return 4.0 * damping * damping * ground_speed_m_s", "return 2.0 * damping * damping * ground_speed_m_s",
       (T + "core/test_l1.py::test_the_l1_distance_and_the_lateral_acceleration_are_parks",
        T + "core/test_l1.py::test_on_a_line_the_closed_loop_has_the_period_and_damping_asked_for"),
       "L1: K_L1 = 2 zeta^2 instead of 4 zeta^2 (the loop's period and damping no longer the parameters)"),
    _m("l1-loiter-sense-dropped", "guidance", "uavguide/guidance/l1.py",
       "a_circ = lo.sense * (a_pd + a_ctr)", "a_circ = (a_pd + a_ctr)",
       T + "core/test_l1.py::test_on_the_loiter_circle_the_command_is_the_centripetal_acceleration",
       "L1 loiter: every circle flown clockwise whatever its direction"),
    _m("npfg-crab-rate-dropped", "guidance", "uavguide/guidance/npfg.py",
       "a_ff = va * (1.0 + w_t / root) * q.curvature_1_m", "a_ff = va * q.curvature_1_m",
       T + "core/test_npfg.py::test_the_curvature_feed_forward_is_the_turn_the_ground_track_needs_in_wind",
       "NPFG: the feed-forward forgets that the crab angle turns with the path"),
    _m("npfg-crosswind-not-cancelled", "guidance", "uavguide/guidance/npfg.py",
       "fx, fy = root * bx - (wx - w_along * bx), root * by - (wy - w_along * by)",
       "fx, fy = root * bx, root * by",
       T + "core/test_npfg.py::test_the_bearing_feasibility_and_the_air_velocity_reference",
       "NPFG: the air-velocity reference does not crab into the cross wind"),
    _m("path-query-curvature-sign", "guidance", "uavguide/paths/query.py",
       "    return (d1[0] * d2[1] - d1[1] * d2[0]) / h2 / sp", "    return (d1[1] * d2[0] - d1[0] * d2[1]) / h2 / sp",
       T + "core/test_path_query.py",
       "path query: the curvature of parametric curves (sinusoid, 3-D curves) has the wrong sign"),
    _m("vector-field-orbit-sense-dropped", "guidance", "uavguide/guidance/vector_field.py",
       "return varphi_rad + sense * (HALF_PI + math.atan(k_orbit * (distance_m - radius_m) / radius_m))",
       "return varphi_rad + (HALF_PI + math.atan(k_orbit * (distance_m - radius_m) / radius_m))",
       T + "core/test_law_contract.py::test_on_the_path_with_its_heading_in_still_air_there_is_no_correction",
       "vector field: every orbit flown clockwise whatever its direction"),
    _m("frenet-serret-lambda2-sign", "guidance", "uavguide/guidance/frenet_serret.py",
       "u2 = x2t - u * k * math.cos(x3) + lambda2 * u * math.sin(x3) - lambda3_1_s * k * x1t",
       "u2 = x2t - u * k * math.cos(x3) - lambda2 * u * math.sin(x3) - lambda3_1_s * k * x1t",
       T + "core/test_frenet_serret.py",
       "Frenet-Serret: the heading-error term of Theorem 1 with the wrong sign"),
    _m("gvf-waypoints-legs-level", "guidance", "uavguide/laws/gvf_waypoints.py",
       "legs.append(Line3D((a[0], a[1], -a[2]), math.atan2(de, dn), math.atan2(dh, horizontal),",
       "legs.append(Line3D((a[0], a[1], -a[2]), math.atan2(de, dn), 0.0,",
       T + "core/test_gvf_waypoints.py::test_the_legs_are_the_straight_segments_between_the_waypoints",
       "waypoint GVF: the legs are level, whatever the waypoints' altitudes"),
    _m("bang-bang-switching-curve-halved", "guidance", "uavguide/guidance/bang_bang.py",
       "math.sqrt(2.0 * accel_max * abs(angle_error_rad))", "math.sqrt(1.0 * accel_max * abs(angle_error_rad))",
       T + "core/test_bang_bang.py",
       "bang-bang: the switching curve of the time-optimal law is sqrt(alpha |e|), not sqrt(2 alpha |e|)"),
    _m("laws-default-k_n-at-one-radius", "mission", "uavguide/laws/gvf.py",
       "d0 = APPROACH_TURN_RADII * turn_radius_m(", "d0 = 1.0 * turn_radius_m(",
       T + "core/test_laws.py::test_gvf_k_n_left_out_points_the_field_45_degrees_in_at_four_turn_radii",
       "default k_n: the field meets the path at 45 degrees one turn radius away, not four"),
    _m("laws-outer-tail-drops-trim-alpha", "guidance", CMDS,
       "flight_path_rad + cfg.pitch_offset_rad, flight_path_rad,", "flight_path_rad, flight_path_rad,",
       T + "core/test_laws.py::test_the_outer_loop_tail_is_the_coordinated_turn",
       "attitude_command: the trim angle of attack is not added to the pitch target"),
    _m("laws-meta-unresolved", "log", "uavguide/laws/__init__.py",
       "    return mission.guidance.log_meta()", "    return type(mission.guidance)(law=mission.guidance.law).log_meta()",
       T + "core/test_laws.py::test_the_law_name_alone_flies_with_working_defaults",
       "log metadata: the law's gains as defaults, not as flown"),
    _m("mission-roll-limit-not-converted", "mission", SCHEMA,
       "return math.radians(self.roll_limit_deg)", "return self.roll_limit_deg",
       T + "mission/test_mission.py::test_radians_properties",
       "airframe.roll_limit_rad: the degrees are returned as radians"),
    _m("mission-physics-rate-multiple-unchecked", "mission", SCHEMA,
       "if ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio):",
       "if ratio < 1 - 1e-9:",
       T + "mission/test_mission.py::test_physics_rate_not_a_multiple",
       "validation: a physics rate that is not an integer multiple of the guidance rate is accepted"),
    _m("mission-steep-descent-accepted", "mission", SCHEMA,
       "if abs(seg.flight_path_deg) > limit]", "if seg.flight_path_deg > limit]",
       T + "mission/test_checks.py::test_segment_steeper_than_the_flight_path_limit_is_rejected_by_name",
       "validation: only climbs are checked against the flight-path limit, not descents"),
    _m("mission-check-frame-wind-sign", "mission", CHECKS,
       "wn, we = wn - frame.velocity_m_s[0], we - frame.velocity_m_s[1]",
       "wn, we = wn + frame.velocity_m_s[0], we + frame.velocity_m_s[1]",
       T + "mission/test_checks.py::test_circle_on_a_frame_moving_with_the_wind_is_not_worse",
       "mission checks: the frame velocity is added to the wind instead of subtracted"),
)


# ------------------------------------------------------------------------------ copies

def make_copy(repo: Path, parent: Path, index: int) -> Path:
    """A copy of the repository's source in ``parent/copy<index>``, self-contained for imports."""
    dest = parent / f"copy{index}"
    dest.mkdir()
    for name in COPIED_DIRS:
        if (repo / name).is_dir():
            shutil.copytree(repo / name, dest / name, ignore=IGNORED, symlinks=True)
    for name in COPIED_FILES:
        if (repo / name).is_file():
            shutil.copy2(repo / name, dest / name)
    for package, folder in DATA_PACKAGES.items():
        link = dest / "uavguide" / package
        if not link.exists() and (dest / folder).is_dir():
            link.symlink_to(Path("..") / folder, target_is_directory=True)
    return dest


def copy_env(copy: Path) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(copy)
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    env.pop("PYTEST_ADDOPTS", None)
    return env


def verify_imports(copy: Path) -> None:
    """Fail loudly unless ``uavguide`` and its data packages resolve inside the copy."""
    code = ("import uavguide, uavguide.missions_data as m, uavguide.aircraft_data as a; "
            "print(uavguide.__file__); print(list(m.__path__)[0]); print(list(a.__path__)[0])")
    proc = subprocess.run([sys.executable, "-c", code], cwd=copy, env=copy_env(copy),
                          capture_output=True, text=True, timeout=120)
    if proc.returncode != 0:
        raise SetupError(f"cannot import uavguide in the copy {copy}:\n{proc.stderr.strip()}")
    root = copy.resolve()
    for line in proc.stdout.splitlines():
        if not Path(line).resolve().is_relative_to(root):
            raise SetupError(f"uavguide resolves outside the copy: {line} (expected under {root}); "
                             "the mutations would not be tested")


class SetupError(Exception):
    """The mutation run cannot start (a snippet, the copy, the unmutated tests)."""


# ------------------------------------------------------------------------------ checks

def check_mutations(mutations: tuple[Mutation, ...], root: Path) -> None:
    """Every ``old`` occurs exactly once, differs from ``new``, and the mutated file compiles;
    every selected test file exists.  Raises SetupError naming each bad mutation."""
    problems = []
    names = [m.name for m in mutations]
    for dup in sorted({n for n in names if names.count(n) > 1}):
        problems.append(f"{dup}: the name is used twice")
    for m in mutations:
        path = root / m.file
        if not path.is_file():
            problems.append(f"{m.name}: {m.file} does not exist")
            continue
        text = path.read_text(encoding="utf-8")
        count = text.count(m.old)
        if count != 1:
            problems.append(f"{m.name}: the snippet occurs {count} times in {m.file} (must be exactly once): "
                            f"{m.old.strip()!r}")
            continue
        if m.old == m.new:
            problems.append(f"{m.name}: old and new are the same")
            continue
        try:
            compile(text.replace(m.old, m.new), str(path), "exec")
        except SyntaxError as exc:
            problems.append(f"{m.name}: the mutated {m.file} does not compile: {exc}")
        for test in m.tests:
            if not (root / test.split("::")[0]).is_file():
                problems.append(f"{m.name}: test file {test.split('::')[0]} does not exist")
    if problems:
        raise SetupError("bad mutation list:\n  " + "\n  ".join(problems))


def union_of_tests(mutations: tuple[Mutation, ...]) -> list[str]:
    """The selected tests, each once; node ids inside a file selected whole are left out."""
    seen: list[str] = []
    for m in mutations:
        for t in m.tests:
            if t not in seen:
                seen.append(t)
    whole = {t for t in seen if "::" not in t}
    return [t for t in seen if "::" not in t or t.split("::")[0] not in whole]


# ------------------------------------------------------------------------------- running

#: the pytest processes running now (stopped on Ctrl-C), and the flag that stops new ones
_RUNNING: set[subprocess.Popen] = set()
_RUNNING_LOCK = threading.Lock()
_STOP = threading.Event()


def run_pytest(copy: Path, tests: list[str] | tuple[str, ...], timeout_s: float,
               stop_first: bool = True) -> tuple[int | None, float, str]:
    """(exit code or None on timeout, seconds, last lines of output) of pytest in the copy."""
    cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider"]
    if stop_first:
        cmd.append("-x")
    cmd += list(tests)
    t0 = time.monotonic()
    if _STOP.is_set():
        raise KeyboardInterrupt
    proc = subprocess.Popen(cmd, cwd=copy, env=copy_env(copy), stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, start_new_session=True)
    with _RUNNING_LOCK:
        _RUNNING.add(proc)
    try:
        out, _ = proc.communicate(timeout=timeout_s)
        code: int | None = proc.returncode
    except subprocess.TimeoutExpired:
        _kill_group(proc)
        out, _ = proc.communicate()
        code = None
    finally:
        with _RUNNING_LOCK:
            _RUNNING.discard(proc)
    tail = "\n".join((out or "").strip().splitlines()[-15:])
    return code, time.monotonic() - t0, tail


def stop_all() -> None:
    """Ctrl-C: start nothing more and stop the pytest processes this script started."""
    _STOP.set()
    with _RUNNING_LOCK:
        procs = list(_RUNNING)
    for proc in procs:
        _kill_group(proc)


def _kill_group(proc: subprocess.Popen) -> None:
    """Stop the pytest process we started and its children (its own process group):
    SIGTERM, then SIGKILL for whatever is left after 5 s."""
    for sig in (signal.SIGTERM, signal.SIGKILL):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            return
        try:
            proc.wait(5.0)
        except subprocess.TimeoutExpired:
            pass


def classify(code: int | None, tail: str = "") -> str:
    """The outcome of a pytest exit code (None: timed out); ``tail`` is the end of its output."""
    if code is None:
        return CAUGHT_TIMEOUT
    if code == 1:
        return CAUGHT
    if code == 0:
        # every selected test skipped: nothing was checked
        return SURVIVED if re.search(r"\b\d+ passed\b", tail) else ERROR
    return ERROR            # 2, 3, 4: usage / internal / collection errors; 5: no tests; < 0: a signal


def run_mutation(m: Mutation, copy: Path, timeout_s: float) -> Result:
    """Apply ``m`` to the copy, run its tests there, restore the file."""
    path = copy / m.file
    original = path.read_text(encoding="utf-8")
    try:
        path.write_text(original.replace(m.old, m.new, 1), encoding="utf-8")
        code, seconds, tail = run_pytest(copy, m.tests, timeout_s)
    finally:
        path.write_text(original, encoding="utf-8")
    outcome = classify(code, tail)
    detail = f"pytest exit {code}\n{tail}" if outcome == ERROR else ""
    return Result(m, outcome, seconds, detail)


def baseline(copies: list[Path], tests: list[str], timeout_s: float) -> None:
    """Run the union of the selected tests unmutated (split over the copies): must pass."""
    groups = [tests[i::len(copies)] for i in range(len(copies))]
    groups = [g for g in groups if g]
    with concurrent.futures.ThreadPoolExecutor(len(groups)) as pool:
        try:
            runs = list(pool.map(lambda a: run_pytest(a[0], a[1], timeout_s * len(a[1]), stop_first=False),
                                 zip(copies, groups)))
        except KeyboardInterrupt:
            stop_all()
            raise
    for group, (code, _, tail) in zip(groups, runs):
        if code == 0 and "skipped" in tail:
            _say(f"warning: some of {' '.join(group)} are skipped; a skipped test catches nothing:\n{tail}")
    bad = [(g, r) for g, r in zip(groups, runs) if r[0] != 0]
    if bad:
        lines = []
        for group, (code, _, tail) in bad:
            lines.append(f"pytest exit {code} on {' '.join(group)}:\n{tail}")
        raise SetupError("the selected tests do not pass unmutated:\n" + "\n".join(lines))


def run_all(mutations: tuple[Mutation, ...], repo: Path, jobs: int, timeout_s: float) -> list[Result]:
    check_mutations(mutations, repo)
    with tempfile.TemporaryDirectory(prefix="uavguide-mutation-") as tmp:
        copies = [make_copy(repo, Path(tmp), i) for i in range(jobs)]
        verify_imports(copies[0])
        check_mutations(mutations, copies[0])        # the snapshot the run uses
        tests = union_of_tests(mutations)
        t0 = time.monotonic()
        _say(f"unmutated: {len(tests)} test selections on {jobs} cop{'y' if jobs == 1 else 'ies'} ...")
        baseline(copies, tests, timeout_s)
        _say(f"unmutated: all pass ({time.monotonic() - t0:.0f} s)")
        free: queue.Queue[Path] = queue.Queue()
        for c in copies:
            free.put(c)
        done = 0
        lock = threading.Lock()
        order = {m.name: i for i, m in enumerate(mutations)}

        def work(m: Mutation) -> Result:
            nonlocal done
            copy = free.get()
            try:
                res = run_mutation(m, copy, timeout_s)
            finally:
                free.put(copy)
            with lock:
                done += 1
                _say(f"[{done:2d}/{len(mutations)}] {res.outcome:16s} {m.name} ({res.seconds:.1f} s)")
                if res.detail:
                    _say("    " + res.detail.replace("\n", "\n    "))
            return res

        with concurrent.futures.ThreadPoolExecutor(jobs) as pool:
            try:
                results = list(pool.map(work, mutations))
            except KeyboardInterrupt:
                stop_all()
                raise
    return sorted(results, key=lambda r: order[r.mutation.name])


def _say(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


# ------------------------------------------------------------------------------ output

def _cell(text: str) -> str:
    """Text for a Markdown table cell (a '|' would end the cell)."""
    return text.replace("|", "\\|")


def _tests_cell(m: Mutation) -> str:
    return "<br>".join(f"`{t.removeprefix(T)}`" for t in m.tests)


def table(mutations: tuple[Mutation, ...], results: list[Result] | None = None) -> str:
    """The Markdown table of the mutations (``--list``) or of their results."""
    if results is None:
        rows = ["| # | area | mutation | file | tests | bug |", "|---|---|---|---|---|---|"]
        for i, m in enumerate(mutations, 1):
            rows.append(f"| {i} | {m.area} | {m.name} | `{m.file}` | {_tests_cell(m)} | {_cell(m.bug)} |")
        return "\n".join(rows)
    rows = ["| # | area | mutation | file | tests | result | seconds |", "|---|---|---|---|---|---|---:|"]
    for i, r in enumerate(results, 1):
        m = r.mutation
        result = f"**{r.outcome}**" if r.outcome in (SURVIVED, ERROR) else r.outcome
        rows.append(f"| {i} | {m.area} | {m.name} | `{m.file}` | {_tests_cell(m)} | {result} | {r.seconds:.1f} |")
    return "\n".join(rows)


def summary(results: list[Result], wall_s: float, jobs: int) -> str:
    """One line: how many were caught, survived, errored, and the wall time."""
    n = len(results)
    caught = sum(r.outcome in (CAUGHT, CAUGHT_TIMEOUT) for r in results)
    timeouts = sum(r.outcome == CAUGHT_TIMEOUT for r in results)
    survived = [r.mutation.name for r in results if r.outcome == SURVIVED]
    errors = [r.mutation.name for r in results if r.outcome == ERROR]
    text = (f"{n} mutations: {caught} caught ({timeouts} by timeout), {len(survived)} survived, "
            f"{len(errors)} errors; wall time {wall_s:.0f} s with --jobs {jobs}.")
    if survived:
        text += f" Survivors: {', '.join(survived)}."
    if errors:
        text += f" Errors: {', '.join(errors)}."
    return text


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--list", action="store_true", help="print the table of mutations and exit")
    ap.add_argument("--only", metavar="SUBSTRING", help="run only the mutations whose name contains SUBSTRING")
    ap.add_argument("--jobs", type=int, default=1, metavar="N", help="parallel copies, one per job (default 1)")
    ap.add_argument("--timeout", type=float, default=DEFAULT_TIMEOUT_S, metavar="S",
                    help=f"seconds per mutation before it counts as caught by timeout (default {DEFAULT_TIMEOUT_S:g})")
    ap.add_argument("--repo", type=Path, default=REPO, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    mutations = tuple(m for m in MUTATIONS if args.only is None or args.only in m.name)
    if not mutations:
        print(f"no mutation name contains {args.only!r}", file=sys.stderr)
        return 2
    if args.list:
        print(table(mutations))
        return 0
    if args.jobs < 1 or not args.timeout > 0:
        print("--jobs must be >= 1 and --timeout > 0", file=sys.stderr)
        return 2
    t0 = time.monotonic()
    try:
        results = run_all(mutations, args.repo.resolve(), min(args.jobs, len(mutations)), args.timeout)
    except SetupError as exc:
        print(f"mutation_check: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("mutation_check: interrupted", file=sys.stderr)
        return 130
    print(table(mutations, results))
    print()
    print(summary(results, time.monotonic() - t0, args.jobs))
    return 0 if all(r.outcome in (CAUGHT, CAUGHT_TIMEOUT) for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
