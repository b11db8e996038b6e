"""The log as Foxglove sees it: real UTC dates, per-run topics, the 3-D scene and the path
on the map; and the reader on logs of both layouts.

Everything is read back with the ``mcap`` package's reader and ``json``; rotations are
checked against rotation matrices built here from the Euler angles, positions against
pymap3d's geodesy.
"""

from __future__ import annotations

import datetime
import io
import json
import math
from pathlib import Path

import numpy as np
import pymap3d
import pytest
from mcap.reader import make_reader

from uavguide.errors import LogError
from uavguide.log.foxglove import aircraft_frame, path_polylines_ned
from uavguide.log.mcap_log import (GuardedWriter, LiveFlightLog, McapFlightWriter, read_flight_log,
                                   run_topic, start_meta, write_flight_log)
from uavguide.mission.loader import load_mission_text
from uavguide.sim.runner import SimOptions, fly_mission
from repo_paths import TEST_DATA

HOME = (52.1, 4.3, 12.5)
START_NS = 1_767_268_800_123_456_789            # 2026-01-01T12:00:00.123456789Z
OLD_LOG = TEST_DATA / "log_layout_v1.mcap"
TWO_RUNS_YAML = """
name: two_runs
model: reduced
initial_states:
  a: {north_m: -120, east_m: 0, altitude_m: 50, heading_deg: 90}
  b-2: {north_m: 0, east_m: 150, altitude_m: 60, heading_deg: 180}
path: {type: circle, center_m: [0, 0], radius_m: 80, direction: 1, altitude_m: 50}
guidance: {law: gvf, k_n: 0.025, k_delta: 1.0, rate_hz: 60}
sim: {duration_s: 3, physics_rate_hz: 60, seed: 0}
"""


def _messages(src):
    if isinstance(src, (str, Path)):
        src = open(src, "rb")
    with src:
        src.seek(0)
        return [(sch, ch, m, json.loads(m.data)) for sch, ch, m in make_reader(src).iter_messages(log_time_order=False)]


def _by_topic(msgs):
    out: dict[str, list] = {}
    for sch, ch, m, d in msgs:
        out.setdefault(ch.topic, []).append((sch, m, d))
    return out


def _small_log(**pose) -> io.BytesIO:
    buf = io.BytesIO()
    w = McapFlightWriter(buf, compression="none", start_unix_ns=START_NS)
    w.write_meta({"mission": "m", "home": dict(zip(("lat_deg", "lon_deg", "alt_msl_m"), HOME))}, {"type": "line"})
    circle = np.column_stack([80 * np.cos(np.linspace(0, 2 * np.pi, 50)),
                              80 * np.sin(np.linspace(0, 2 * np.pi, 50)), np.full(50, -50.0)])
    w.write_path_geometry("main", circle + [100.0, 0.0, 0.0], HOME)
    args = dict(north_m=100.0, east_m=50.0, down_m=-30.0, roll_rad=0.0, pitch_rad=0.0,
                yaw_rad=math.pi / 2) | pose
    w.write_pose("main", 1.5, **args)
    w.write_pose("main", 1.7, math.nan, 0.0, 0.0, 0.0, 0.0, 0.0)        # skipped: not finite
    w.write_row("main", "state", {"t_s": 1.5, "north_m": 100.0})
    w.close()
    buf.seek(0)
    return buf


def _rot_from_quaternion(x, y, z, w):
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def test_frame_transform_schema_payload_and_a_yaw_of_90_deg_points_east():
    by = _by_topic(_messages(_small_log()))
    (schema, msg, tf), = by[run_topic("main", "transform")]        # one: the NaN pose was skipped
    assert schema.name == "foxglove.FrameTransform" and schema.encoding == "jsonschema"
    js = json.loads(schema.data)
    need = {"timestamp", "parent_frame_id", "child_frame_id", "translation", "rotation"}
    assert set(js["required"]) >= need and set(tf) >= need
    assert tf["parent_frame_id"] == "map" and tf["child_frame_id"] == aircraft_frame("main") == "main/aircraft"
    assert tf["timestamp"]["sec"] * 10 ** 9 + tf["timestamp"]["nsec"] == msg.log_time == START_NS + 1_500_000_000
    # ENU map frame: x east, y north, z up
    assert tf["translation"] == {"x": 50.0, "y": 100.0, "z": 30.0}
    q = tf["rotation"]
    assert math.isclose(math.sqrt(sum(v * v for v in q.values())), 1.0, abs_tol=1e-12)
    forward = _rot_from_quaternion(q["x"], q["y"], q["z"], q["w"]) @ [1.0, 0.0, 0.0]
    assert np.allclose(forward, [1.0, 0.0, 0.0], atol=1e-12)          # heading 90 deg: east


@pytest.mark.parametrize("roll_deg,pitch_deg,yaw_deg", [(0, 0, 0), (0, 0, 90), (0, 30, 0), (30, 0, 0),
                                                        (-20, 10, 200), (45, -35, -75)])
def test_the_rotation_is_the_states_attitude_in_enu_flu(roll_deg, pitch_deg, yaw_deg):
    r, p, y = (math.radians(v) for v in (roll_deg, pitch_deg, yaw_deg))
    by = _by_topic(_messages(_small_log(roll_rad=r, pitch_rad=p, yaw_rad=y)))
    q = by[run_topic("main", "transform")][0][2]["rotation"]
    R = _rot_from_quaternion(q["x"], q["y"], q["z"], q["w"])
    assert np.allclose(R @ R.T, np.eye(3), atol=1e-12) and np.isclose(np.linalg.det(R), 1.0)
    # the nose in NED from the Euler angles, then in ENU (e, n, -d)
    nose_ned = [math.cos(y) * math.cos(p), math.sin(y) * math.cos(p), -math.sin(p)]
    assert np.allclose(R @ [1, 0, 0], [nose_ned[1], nose_ned[0], -nose_ned[2]], atol=1e-12)
    # the right wing (FRD +y) in NED: R_z(yaw) R_y(pitch) R_x(roll) e_y; FLU's +y is the left wing
    right_ned = [math.cos(y) * math.sin(p) * math.sin(r) - math.sin(y) * math.cos(r),
                 math.sin(y) * math.sin(p) * math.sin(r) + math.cos(y) * math.cos(r),
                 math.cos(p) * math.sin(r)]
    assert np.allclose(R @ [0, -1, 0], [right_ned[1], right_ned[0], -right_ned[2]], atol=1e-12)
    if roll_deg == 30:                    # right wing down: the left wing (FLU +y) goes up
        assert (R @ [0, 1, 0])[2] == pytest.approx(0.5)
    if pitch_deg == 30:                   # nose up
        assert (R @ [1, 0, 0])[2] == pytest.approx(0.5)


def test_scene_update_has_the_path_and_the_aircraft_model():
    by = _by_topic(_messages(_small_log()))
    scenes = by[run_topic("main", "scene")]
    assert {s.name for s, _, _ in scenes} == {"foxglove.SceneUpdate"}
    js = json.loads(scenes[0][0].data)
    assert set(js["required"]) == {"deletions", "entities"}
    entities = {e["id"]: e for _, _, d in scenes for e in d["entities"]}
    path, plane = entities["path"], entities["aircraft"]
    ent_required = set(js["properties"]["entities"]["items"]["required"])
    assert ent_required <= set(path) and ent_required <= set(plane)
    assert path["frame_id"] == "map" and not path["frame_locked"]
    assert plane["frame_id"] == "main/aircraft" and plane["frame_locked"]       # moves with its frame
    assert path["lifetime"] == {"sec": 0, "nsec": 0} == plane["lifetime"]
    line = path["lines"][0]
    assert line["type"] == 0 and len(line["points"]) == 50
    assert line["points"][0] == {"x": 0.0, "y": 180.0, "z": 50.0}             # NED (180, 0, -50) in ENU
    assert len(plane["cubes"]) >= 2 and plane["arrows"][0]["pose"]["orientation"]["w"] == 1.0


def test_geojson_path_is_placed_about_home_in_lon_lat_order():
    by = _by_topic(_messages(_small_log()))
    (schema, msg, payload), = by[run_topic("main", "path_geojson")]
    assert schema.name == "foxglove.GeoJSON" and json.loads(schema.data)["required"] == ["geojson"]
    gj = json.loads(payload["geojson"])
    assert gj["type"] == "FeatureCollection"
    feat = gj["features"][0]
    assert feat["geometry"]["type"] == "LineString" and feat["properties"]["name"]
    coords = np.array(feat["geometry"]["coordinates"])
    lon, lat, alt = coords[0]
    assert abs(lon - HOME[1]) < 0.01 and abs(lat - HOME[0]) < 0.01          # [lon, lat], near home
    n, e, d = pymap3d.geodetic2ned(coords[:, 1], coords[:, 0], coords[:, 2], *HOME)
    circle = np.column_stack([100 + 80 * np.cos(np.linspace(0, 2 * np.pi, 50)),
                              80 * np.sin(np.linspace(0, 2 * np.pi, 50)), np.full(50, -50.0)])
    # coordinates rounded to 1e-8 deg and 1 cm: within 2 cm of the points given
    assert np.max(np.abs(np.column_stack([n, e, d]) - circle)) < 0.02


def test_log_times_are_utc_from_the_start_and_t_s_stays_exact():
    msgs = _messages(_small_log())
    for _, ch, m, d in msgs:
        assert datetime.datetime.fromtimestamp(m.log_time / 1e9, tz=datetime.timezone.utc).year == 2026
        assert m.publish_time == m.log_time
    meta = next(d for _, ch, _, d in msgs if ch.topic == "/uavguide/meta")
    assert meta["start_unix_ns"] == START_NS and meta["start_utc"] == "2026-01-01T12:00:00.123456789Z"
    row = next((m, d) for _, ch, m, d in msgs if ch.topic == run_topic("main", "state"))
    assert row[1]["t_s"] == 1.5 and row[0].log_time == START_NS + 1_500_000_000
    assert start_meta(0)["start_utc"] == "1970-01-01T00:00:00.000000000Z"
    with pytest.raises(LogError):
        McapFlightWriter(io.BytesIO(), start_unix_ns=-1)
    # a meta holding another start than the writer's is refused
    with McapFlightWriter(io.BytesIO(), start_unix_ns=START_NS) as w:
        with pytest.raises(LogError, match="start_unix_ns"):
            w.write_meta({"start_unix_ns": START_NS + 1}, {})


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory):
    """A short simulator flight of two runs, streamed live and written complete."""
    mission = load_mission_text(TWO_RUNS_YAML, "<test>")
    d = tmp_path_factory.mktemp("two_runs")
    live = LiveFlightLog(d / "live.mcap", fsync=False)
    result = fly_mission(mission, SimOptions(), log_sink=live)
    live.close()
    write_flight_log(result.log, d / "flight.mcap")
    return result, d


def test_per_run_topics_of_a_two_run_sim_log_do_not_mix(two_runs):
    result, d = two_runs
    for name in ("flight.mcap", "live.mcap"):
        if name == "live.mcap":          # the streamed log has no footer: read it as a stream
            from mcap.stream_reader import StreamReader
            from mcap.records import Channel, Message, Schema
            chans, schemas, msgs = {}, {}, []
            with open(d / name, "rb") as fh:
                try:
                    for rec in StreamReader(fh).records:
                        if isinstance(rec, Schema):
                            schemas[rec.id] = rec
                        elif isinstance(rec, Channel):
                            chans[rec.id] = rec
                        elif isinstance(rec, Message):
                            ch = chans[rec.channel_id]
                            msgs.append((schemas[ch.schema_id], ch, rec, json.loads(rec.data)))
                except Exception:
                    pass                     # the end of a cut log
        else:
            msgs = _messages(d / name)
        by = _by_topic(msgs)
        for run, frame in (("a", "a/aircraft"), ("b-2", "b-2/aircraft")):
            mine = {t for t in by if t.startswith(f"/uavguide/{run}/")}
            assert {t.rsplit("/", 1)[1] for t in mine} >= {
                "state", "command", "diagnostics", "status", "location", "transform", "scene", "path_geojson"}
            for t in mine:
                for sch, m, p in by[t]:
                    if "run" in p:
                        assert p["run"] == run, t
            assert {p["frame_id"] for _, _, p in by[run_topic(run, "location")]} == {run}
            assert {p["child_frame_id"] for _, _, p in by[run_topic(run, "transform")]} == {frame}
            ts = [p["t_s"] for _, _, p in by[run_topic(run, "state")]]
            assert ts == sorted(ts) and len(ts) == 181       # one run's rows only: 3 s at 60 Hz
            tf = by[run_topic(run, "transform")]
            assert len(tf) == 31                              # 10 Hz
            year = datetime.datetime.now(datetime.timezone.utc).year
            assert all(abs(datetime.datetime.fromtimestamp(m.log_time / 1e9, tz=datetime.timezone.utc).year
                           - year) <= 1 for _, m, _ in tf)
        assert not any(t in by for t in ("/uavguide/state", "/uavguide/location", "/uavguide/status"))
    # the drawn path is the mission's circle, at its altitude
    pl = path_polylines_ned(result.log.path)
    r = np.hypot(pl[0][:, 0], pl[0][:, 1])
    assert np.allclose(r, 80.0, atol=0.05) and np.all(pl[0][:, 2] == -50.0)


def test_the_reader_round_trips_new_logs_and_reads_layout_1(two_runs, tmp_path):
    result, d = two_runs
    back = read_flight_log(d / "flight.mcap")
    assert back.meta == result.log.meta and [r.name for r in back.runs] == ["a", "b-2"]
    for ra, rb in zip(result.log.runs, back.runs):
        assert rb.status == ra.status and list(rb.channels) == list(ra.channels)
        for ch, cols in ra.channels.items():
            for k, col in cols.items():
                assert np.array_equal(rb.channels[ch][k], col, equal_nan=True), (ra.name, ch, k)
    assert back.meta["start_unix_ns"] == result.log.meta["start_unix_ns"]
    # a log of layout 1 (written before this change: /uavguide/<channel>, times from 0)
    old = _messages(OLD_LOG)
    topics = {ch.topic for _, ch, _, _ in old}
    assert "/uavguide/state" in topics and "/uavguide/location" in topics
    log = read_flight_log(OLD_LOG)
    raw_rows: dict[tuple[str, str], list] = {}
    for _, ch, m, p in old:
        name = ch.topic.split("/")[-1]
        if name in ("meta", "path", "location", "status"):
            continue
        raw_rows.setdefault((p["run"], name), []).append(p)
    assert [r.name for r in log.runs] == ["start_a", "start b/2"]
    assert [r.status for r in log.runs] == ["completed", "diverged"]
    for (run, ch), rows in raw_rows.items():
        cols = log.run(run).channels[ch]
        for k in rows[0]:
            if k == "run":
                continue
            want = [r[k] for r in rows]
            got = cols[k].tolist()
            assert [g if not (isinstance(g, float) and math.isnan(g)) else None for g in got] == want, (run, ch, k)
    # ... and written again it is a layout-2 log that reads back the same
    buf = io.BytesIO()
    write_flight_log(log, buf)
    again = read_flight_log(io.BytesIO(buf.getvalue()))
    assert again.meta == log.meta and [r.name for r in again.runs] == [r.name for r in log.runs]
    for ra, rb in zip(log.runs, again.runs):
        for ch, cols in ra.channels.items():
            for k, col in cols.items():
                g = rb.channels[ch][k]
                if col.dtype == object:
                    assert g.tolist() == col.tolist()
                else:
                    assert np.array_equal(g, col, equal_nan=True) and np.array_equal(np.signbit(g), np.signbit(col))
    new_topics = {ch.topic for _, ch, _, _ in _messages(io.BytesIO(buf.getvalue()))}
    assert run_topic("start b/2", "state") == "/uavguide/start%20b%2F2/state" and run_topic("start b/2", "state") in new_topics


def test_guarded_writer_passes_the_new_writes_and_reports_a_failure_once():
    said = []
    w = McapFlightWriter(io.BytesIO())
    g = GuardedWriter(w, said.append)
    g.write_meta({"mission": "m"}, {"type": "line"})
    g.write_pose("main", 0.0, 0.0, 0.0, -50.0, 0.0, 0.0, 0.0)
    g.write_path_geometry("main", np.array([[0.0, 0.0, -50.0], [10.0, 0.0, -50.0]]), HOME)
    assert said == []
    w.close()                                          # the disk went away
    g.write_pose("main", 0.1, 0.0, 0.0, -50.0, 0.0, 0.0, 0.0)
    g.write_path_geometry("main", np.array([[0.0, 0.0, -50.0], [10.0, 0.0, -50.0]]), HOME)
    g.write_row("main", "state", {"t_s": 0.2})
    assert len(said) == 1 and "write_pose" in said[0]
