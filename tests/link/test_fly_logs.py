"""The logs of a real ``uavguide fly`` against the built-in SITL, read by outside tools:
pymavlink's mavlogdump.py reads ``flight.tlog`` (every message in and out, UTC stamps), the
``mcap`` package reads ``flight.mcap`` (UTC log times, structured raw MAVLink, per-run topics,
the Foxglove messages), and every topic the shipped Foxglove layout names is in the log."""

from __future__ import annotations

import datetime
import json
import math
import os
import shutil
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import pytest
from mcap.reader import make_reader
from foxglove_kit import LAYOUT, layout_topics

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def fly_log(tmp_path_factory):
    out = tmp_path_factory.mktemp("fly")
    start = time.time()
    p = subprocess.run([sys.executable, "-m", "uavguide.cli.main", "fly", "circle_wind", "--sitl-model", "reduced",
                        "--speedup", "2", "--duration", "15", "--log", str(out), "--json"],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-3000:]
    return out, json.loads(p.stdout), start, time.time()


def _mcap(path: Path):
    with open(path, "rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        topics = {ch.topic: summary.schemas[ch.schema_id].name for ch in summary.channels.values()}
        msgs = [(ch.topic, m.log_time, json.loads(m.data)) for _, ch, m in reader.iter_messages()]
    return topics, msgs


def test_mavlogdump_reads_the_tlog_with_every_message_in_and_out(fly_log):
    out, summary, start, end = fly_log
    script = shutil.which("mavlogdump.py", path=os.path.dirname(sys.executable))
    if script is None:
        pytest.skip("pymavlink's mavlogdump.py is not installed next to this Python")
    js = subprocess.run([sys.executable, script, "--format", "json", str(out / "flight.tlog")],
                        capture_output=True, text=True, timeout=120, env=dict(os.environ, TZ="UTC"))
    assert js.returncode == 0, js.stderr[-2000:]
    rows = [json.loads(ln) for ln in js.stdout.splitlines() if ln.startswith("{")]
    types = Counter(r["meta"]["type"] for r in rows)
    link = summary["link"]
    # what the daemon sent: every SET_ATTITUDE_TARGET and heartbeat it counted
    assert types["SET_ATTITUDE_TARGET"] == link["commands_sent"] > 500
    assert types["HEARTBEAT"] >= link["messages_out_by_type"]["HEARTBEAT"] + 10     # ours and the vehicle's
    ours = [r for r in rows if r["meta"]["type"] == "HEARTBEAT" and r["data"]["type"] == 18]   # ONBOARD_CONTROLLER
    assert len(ours) == link["messages_out_by_type"]["HEARTBEAT"]
    # what it received (nothing was rate-limited in a clean flight)
    assert not link["mavlink_in_unlogged"]
    for mtype, n in link["messages_in_by_type"].items():
        if mtype != "BAD_DATA":
            assert types[mtype] >= n, mtype
    stamps = [r["meta"]["timestamp"] for r in rows]
    assert start - 1.0 <= stamps[0] and stamps[-1] <= end + 1.0          # UTC, this run's
    assert all(b >= a - 0.05 for a, b in zip(stamps, stamps[1:]))        # in order (two threads' worth of slack)


def test_the_mcap_has_utc_times_structured_mavlink_and_per_run_topics(fly_log):
    out, _, start, end = fly_log
    topics, msgs = _mcap(out / "flight.mcap")
    meta = next(d for t, _, d in msgs if t == "/uavguide/meta")
    assert abs(meta["start_unix_ns"] / 1e9 - start) < 30.0
    assert datetime.datetime.fromisoformat(meta["start_utc"].replace("Z", "+00:00")).year == \
        datetime.datetime.fromtimestamp(start, tz=datetime.timezone.utc).year
    state_times = [lt for t, lt, _ in msgs if t == "/uavguide/main/state"]
    assert start - 30.0 <= state_times[0] / 1e9 <= end                  # not 1970
    rows = [d for t, _, d in msgs if t == "/uavguide/main/mavlink_in" and d["type"] == "ATTITUDE"]
    assert rows and isinstance(rows[0]["fields"], dict)
    assert all(abs(r["fields"]["roll"]) < math.pi for r in rows)      # a plottable number, not text
    assert {"/uavguide/main/state", "/uavguide/main/command", "/uavguide/main/location",
            "/uavguide/main/transform", "/uavguide/main/scene", "/uavguide/main/path_geojson"} <= set(topics)
    assert topics["/uavguide/main/transform"] == "foxglove.FrameTransform"
    assert topics["/uavguide/main/path_geojson"] == "foxglove.GeoJSON"
    assert topics["/uavguide/main/scene"] == "foxglove.SceneUpdate"


def test_the_planned_path_on_the_map_is_the_missions_circle(fly_log):
    """The GeoJSON line is the 80 m circle about the mission's home: checked with pymap3d."""
    import pymap3d

    from uavguide.mission.loader import load_mission

    out, *_ = fly_log
    home = load_mission("circle_wind").home
    _, msgs = _mcap(out / "flight.mcap")
    geo = json.loads(next(d for t, _, d in msgs if t == "/uavguide/main/path_geojson")["geojson"])
    coords = [c for f in geo["features"] for c in f["geometry"]["coordinates"]]
    assert len(coords) > 50
    radii = []
    for lon, lat, *_ in coords:
        n, e, _ = pymap3d.geodetic2ned(lat, lon, home.alt_msl_m, home.lat_deg, home.lon_deg, home.alt_msl_m)
        radii.append(math.hypot(n, e))
    assert min(radii) > 79.0 and max(radii) < 81.0


def test_every_topic_the_layout_names_is_in_a_fly_log(fly_log):
    out, *_ = fly_log
    topics, _ = _mcap(out / "flight.mcap")
    named = layout_topics(json.loads(LAYOUT.read_text()))
    assert named, "the layout names no topic"
    assert named <= set(topics), sorted(named - set(topics))
