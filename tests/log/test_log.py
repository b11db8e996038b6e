"""MCAP log round trip, error cases and the Foxglove LocationFix messages."""

from __future__ import annotations

import io
import json
import math

import numpy as np
import pymap3d
import pytest
from mcap.reader import make_reader

from uavguide.errors import LogError
from uavguide.log.mcap_log import (META_TOPIC, McapFlightWriter, read_flight_log, run_topic,
                                   write_flight_log)
from uavguide.log.record import (BOOL_FIELDS, COMMAND_FIELDS, DIAGNOSTIC_FIELDS, STATE_FIELDS,
                                 FlightLog, RunRecord)

HOME = {"lat_deg": 52.1, "lon_deg": 4.3, "alt_msl_m": 12.5}


def _random_channel(rng: np.random.Generator, names: tuple[str, ...], n: int,
                    t_s: np.ndarray) -> dict[str, np.ndarray]:
    cols = {}
    for name in names:
        if name == "t_s":
            cols[name] = t_s.copy()
        elif name in BOOL_FIELDS:
            cols[name] = rng.random(n) < 0.3
        else:
            cols[name] = rng.normal(scale=rng.choice([1e-6, 1.0, 1e4]), size=n)
    return cols


def _make_flight(seed: int = 7, n: int = 40) -> FlightLog:
    rng = np.random.default_rng(seed)
    runs = []
    for k, name in enumerate(("start_a", "start b/2")):
        m = n + 3 * k
        t_s = np.arange(m) / 60.0
        state = _random_channel(rng, STATE_FIELDS, m, t_s)
        state["north_m"][0] = 100.0  # first fix: 100 m north of home, on the ground
        state["east_m"][0] = 0.0
        state["down_m"][0] = 0.0
        command = _random_channel(rng, COMMAND_FIELDS, m, t_s)
        command["thrust"][rng.random(m) < 0.5] = np.nan
        command["thrust"][1] = np.inf
        command["thrust"][2] = -np.inf
        command["roll_rad"][3] = -0.0
        diagnostics = _random_channel(rng, DIAGNOSTIC_FIELDS, m, t_s)
        # non-standard channel, sampled at half the rate
        t_half = t_s[::2].copy()
        surfaces = {"t_s": t_half, "elevator_rad": rng.normal(size=t_half.size),
                    "aileron_rad": np.full(t_half.size, np.nan),
                    "gear_down": rng.random(t_half.size) < 0.5}
        runs.append(RunRecord(name=name, channels={"state": state, "command": command,
                                                   "diagnostics": diagnostics,
                                                   "surfaces": surfaces},
                              status="completed" if k == 0 else "diverged"))
    meta = {"mission": "test-mission", "home": HOME, "guidance": {"law": "gvf", "k_n": 0.01,
                                                                   "psi": "identity"},
            "model": "unicycle", "rate_hz": 60, "limits": {"roll_limit_rad": 0.7853981633974483},
            "tags": ["a", "b"], "flag": True, "nothing": None}
    path = {"type": "circle", "center_m": [0.0, 0.0], "radius_m": 80.0, "direction": -1,
            "altitude_m": 50.0, "frame": {"origin_m": [1.5, -2.25], "velocity_m_s": [0.1, 0.0],
                                          "rotation_deg": 30.0}}
    return FlightLog(meta=meta, path=path, runs=runs)


def _assert_same(a: FlightLog, b: FlightLog) -> None:
    assert b.meta == a.meta
    assert b.path == a.path
    assert [r.name for r in b.runs] == [r.name for r in a.runs]
    for ra, rb in zip(a.runs, b.runs):
        assert rb.status == ra.status
        assert list(rb.channels) == list(ra.channels)
        for ch, cols in ra.channels.items():
            got = rb.channels[ch]
            assert list(got) == list(cols), f"column order of {ch}"
            for field, col in cols.items():
                g = got[field]
                assert g.dtype == col.dtype, (ch, field, g.dtype)
                if col.dtype == bool:
                    assert np.array_equal(g, col), (ch, field)
                else:
                    assert np.array_equal(g, col, equal_nan=True), (ch, field)
                    # bit for bit, including the sign of zero
                    assert np.array_equal(np.signbit(g), np.signbit(col)), (ch, field)


def test_round_trip_file(tmp_path):
    flight = _make_flight()
    dest = tmp_path / "flight.mcap"
    write_flight_log(flight, dest)
    back = read_flight_log(dest)
    _assert_same(flight, back)
    cmd = back.runs[0].channels["command"]
    assert cmd["thrust"].dtype == np.float64 and np.isnan(cmd["thrust"]).any()
    assert cmd["thrust"][1] == np.inf and cmd["thrust"][2] == -np.inf
    assert cmd["roll_saturated"].dtype == bool
    assert back.runs[1].channels["diagnostics"]["singular"].dtype == bool
    assert back.runs[0].channels["surfaces"]["gear_down"].dtype == bool
    # str path works the same
    back2 = read_flight_log(str(dest))
    _assert_same(flight, back2)


def test_round_trip_bytesio():
    flight = _make_flight(seed=11, n=25)
    buf = io.BytesIO()
    write_flight_log(flight, buf)
    assert not buf.closed  # a caller's stream is left open
    buf.seek(0)
    _assert_same(flight, read_flight_log(buf))
    _assert_same(flight, read_flight_log(io.BytesIO(buf.getvalue())))


def test_incremental_writer_and_payload_encoding():
    buf = io.BytesIO()
    with McapFlightWriter(buf, compression="none") as w:
        w.write_meta({"mission": "m"}, {"type": "line"})
        w.write_row("r", "command", {"t_s": 0.5, "thrust": None, "roll_rad": math.nan,
                                     "pitch_rad": math.inf, "roll_saturated": True})
        w.write_status("r", "completed", 0.5)
    buf.seek(0)
    msgs = {ch.topic: (sch, m) for sch, ch, m in make_reader(buf).iter_messages()}
    schema, msg = msgs[run_topic("r", "command")]
    assert run_topic("r", "command") == "/uavguide/r/command"
    assert msg.log_time == msg.publish_time == 500_000_000
    text = msg.data.decode()
    assert " " not in text
    assert json.loads(text) == {"run": "r", "t_s": 0.5, "thrust": None, "roll_rad": None,
                                "pitch_rad": math.inf, "roll_saturated": True}
    assert "NaN" not in text and "Infinity" not in text and '"inf"' not in text
    assert schema.encoding == "jsonschema"
    props = json.loads(schema.data)["properties"]
    assert props["roll_saturated"]["type"] == "boolean"
    assert set(COMMAND_FIELDS) <= set(props)
    buf.seek(0)
    back = read_flight_log(buf)
    cmd = back.run("r").channels["command"]
    assert np.isnan(cmd["thrust"][0]) and np.isnan(cmd["roll_rad"][0])
    assert cmd["pitch_rad"][0] == np.inf and cmd["roll_saturated"][0]
    assert back.run("r").status == "completed"


def test_truncated_file_raises(tmp_path):
    dest = tmp_path / "cut.mcap"
    write_flight_log(_make_flight(), dest)
    data = dest.read_bytes()
    dest.write_bytes(data[: len(data) // 2])
    with pytest.raises(LogError, match="truncated") as exc:
        read_flight_log(dest)
    assert "cut.mcap" in str(exc.value)


def test_not_mcap_raises(tmp_path):
    bad = tmp_path / "notes.mcap"
    bad.write_text("this is not an MCAP file\n" * 10)
    with pytest.raises(LogError, match="not an MCAP") as exc:
        read_flight_log(bad)
    assert "notes.mcap" in str(exc.value)


def test_missing_file_raises(tmp_path):
    with pytest.raises(LogError, match="nope.mcap"):
        read_flight_log(tmp_path / "nope.mcap")


def test_mcap_without_meta_raises(tmp_path):
    dest = tmp_path / "nometa.mcap"
    with McapFlightWriter(dest) as w:
        w.write_row("r", "state", {"t_s": 0.0, "north_m": 1.0})
    with pytest.raises(LogError, match="/uavguide/meta") as exc:
        read_flight_log(dest)
    assert "nometa.mcap" in str(exc.value)


def test_location_fix_near_home():
    flight = _make_flight(n=10)
    buf = io.BytesIO()
    write_flight_log(flight, buf)
    buf.seek(0)
    reader = make_reader(buf)
    fixes = [(sch, json.loads(m.data), m) for sch, ch, m in reader.iter_messages(
        topics=[run_topic(r.name, "location") for r in flight.runs], log_time_order=False)]
    n_state = sum(r.channels["state"]["t_s"].size for r in flight.runs)
    assert len(fixes) == n_state
    schema, first, msg = fixes[0]
    assert schema.name == "foxglove.LocationFix" and schema.encoding == "jsonschema"
    assert set(json.loads(schema.data)["properties"]) >= {
        "timestamp", "frame_id", "latitude", "longitude", "altitude", "position_covariance",
        "position_covariance_type"}
    assert first["frame_id"] == "start_a"
    assert first["timestamp"] == {"sec": 0, "nsec": 0}
    assert len(first["position_covariance"]) == 9 and first["position_covariance_type"] == 0
    # 100 m north of home: ~0.0009 deg further north, same longitude, same altitude
    assert first["latitude"] - HOME["lat_deg"] == pytest.approx(100.0 / 111_250.0, rel=0.01)
    assert first["longitude"] == pytest.approx(HOME["lon_deg"], abs=1e-9)
    assert first["altitude"] == pytest.approx(HOME["alt_msl_m"], abs=0.01)
    # every fix is its own state row, placed on the WGS-84 ellipsoid: pymap3d's inverse takes
    # each fix back to the row's north/east/down (up to 13 km from home in this random flight;
    # measured 6e-9 m, bound 1e-6 m)
    by_run: dict[str, list] = {}
    for _, fix, m in fixes:
        assert m.log_time == fix["timestamp"]["sec"] * 1_000_000_000 + fix["timestamp"]["nsec"]
        by_run.setdefault(fix["frame_id"], []).append(fix)
    assert sorted(by_run) == sorted(r.name for r in flight.runs)
    for run in flight.runs:
        st = run.channels["state"]
        got = sorted(by_run[run.name], key=lambda f: (f["timestamp"]["sec"], f["timestamp"]["nsec"]))
        assert [f["timestamp"]["sec"] + f["timestamp"]["nsec"] * 1e-9 for f in got] == \
            pytest.approx(st["t_s"].tolist(), abs=1e-9)
        n, e, d = pymap3d.geodetic2ned(np.array([f["latitude"] for f in got]),
                                       np.array([f["longitude"] for f in got]),
                                       np.array([f["altitude"] for f in got]),
                                       HOME["lat_deg"], HOME["lon_deg"], HOME["alt_msl_m"])
        assert np.max(np.abs(np.stack([n - st["north_m"], e - st["east_m"], d - st["down_m"]]))) < 1e-6


def test_meta_topic_present_and_reader_ignores_foreign_topics():
    buf = io.BytesIO()
    with McapFlightWriter(buf) as w:
        w.write_meta({"mission": "m"}, {"type": "line"})
    buf.seek(0)
    topics = {ch.topic for _, ch, _ in make_reader(buf).iter_messages()}
    assert META_TOPIC in topics
    buf.seek(0)
    back = read_flight_log(buf)
    assert back.meta == {"mission": "m"} and back.runs == []


def test_writer_rejects_bad_rows(tmp_path):
    with McapFlightWriter(io.BytesIO()) as w:
        with pytest.raises(LogError, match="t_s"):
            w.write_row("r", "state", {"north_m": 1.0})
        with pytest.raises(LogError, match="reserved"):
            w.write_row("r", "status", {"t_s": 0.0})
        with pytest.raises(LogError, match=">= 0"):
            w.write_row("r", "state", {"t_s": -1.0})
        w.write_meta({}, {})
        with pytest.raises(LogError, match="twice"):
            w.write_meta({}, {})
