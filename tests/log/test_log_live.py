"""The live log finished in place (:meth:`LiveFlightLog.finish`): a complete, indexed MCAP that
reads back as the log ``write_flight_log`` writes of the same flight, with the rows encoded
column-wise byte for byte as ``McapFlightWriter.write_row`` encodes them; a live log that is
never finished (kill -9) still recovers."""

from __future__ import annotations

import io
import json
import math
import struct

import numpy as np
import pytest

from uavguide.errors import LogError
from uavguide.log.mcap_log import (META_TOPIC, LiveFlightLog, McapFlightWriter, _LiveChannel,
                                   read_flight_log, replace_flight_log, write_flight_log)
from uavguide.log.record import BOOL_FIELDS
from uavguide.mission.loader import load_mission
from uavguide.sim.runner import SimOptions, fly_mission

WARNINGS = [{"code": "test_warning", "message": "a warning the summary adds after the flight"}]


def _fly(path, mission="seed000_sinusoid", duration_s=12.0, **live_options):
    live = LiveFlightLog(path, fsync=False, **live_options)
    try:
        result = fly_mission(load_mission(mission), SimOptions(model="reduced", duration_s=duration_s),
                             log_sink=live)
    finally:
        live.close()
    result.log.meta["warnings"] = result.log.meta["warnings"] + WARNINGS   # as uavguide sim does
    return live, result


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """A two-run flight (reduced model), its live log finished in place."""
    path = tmp_path_factory.mktemp("live") / "flight.mcap"
    live, result = _fly(path, "seed000_cassini_moving", 3.0)
    assert len(result.log.runs) > 1
    assert live.finish(result.log) is True
    return path, result.log


def _assert_same_flight(a, b):
    assert a.meta == b.meta
    assert a.path == b.path
    assert [r.name for r in a.runs] == [r.name for r in b.runs]
    assert [r.status for r in a.runs] == [r.status for r in b.runs]
    for ra, rb in zip(a.runs, b.runs):
        assert list(ra.channels) == list(rb.channels)
        for ch, cols in ra.channels.items():
            assert list(cols) == list(rb.channels[ch]), ch
            for k, x in cols.items():
                y = rb.channels[ch][k]
                assert x.dtype == y.dtype and len(x) == len(y), (ch, k)
                assert np.array_equal(x, y, equal_nan=True), (ch, k)


def _messages(path):
    """(topic, sequence, log_time, data) of every message record, front to back, read with
    the mcap library's stream reader (no index)."""
    from mcap.records import Channel, Message
    from mcap.stream_reader import StreamReader

    topics, out = {}, []
    with open(path, "rb") as f:
        for rec in StreamReader(f, validate_crcs=True).records:
            if isinstance(rec, Channel):
                topics[rec.id] = rec.topic
            elif isinstance(rec, Message):
                out.append((topics[rec.channel_id], rec.sequence, rec.log_time, rec.data))
    return out


def test_the_finished_live_log_reads_back_as_write_flight_log_writes_it(finished):
    path, flight = finished
    log = read_flight_log(path)                       # the strict reader: footer, index, CRCs
    assert "recovered" not in log.meta
    assert log.meta["warnings"][-1] == WARNINGS[0]    # the final meta, not the one at the start
    buf = io.BytesIO()
    write_flight_log(flight, buf)
    buf.seek(0)
    _assert_same_flight(log, read_flight_log(buf))
    # and what recover=True reads of it is the same (a complete log reads the same either way)
    _assert_same_flight(read_flight_log(path, recover=True), log)


def test_the_live_rows_are_the_bytes_write_flight_log_writes(finished):
    """Every message but the meta (rows, fixes, transforms, scene, status) has the topic,
    sequence number, log time and payload bytes write_flight_log gives it."""
    path, flight = finished
    written = path.parent / "reference.mcap"
    write_flight_log(flight, written)
    live = [m for m in _messages(path) if m[0] != META_TOPIC]
    ref = [m for m in _messages(written) if m[0] != META_TOPIC]
    assert {m[0].rsplit("/", 1)[-1] for m in ref} >= {"state", "command", "diagnostics", "status",
                                                      "location", "transform", "scene"}
    assert sorted(live) == sorted(ref)
    # and each topic's messages come in the same order
    for topic in {m[0] for m in ref}:
        assert [m for m in live if m[0] == topic] == [m for m in ref if m[0] == topic], topic


def test_encoding_ahead_of_the_flush_changes_no_message(tmp_path):
    """LiveFlightLog.encode_ahead (what the forked writer does between batches): steps encoded
    in several batches before the chunk that holds them is written give the messages
    write_flight_log writes, and the log still finishes in place, indexed and CRC-checked."""
    path = tmp_path / "ahead.mcap"
    live = LiveFlightLog(path, fsync=False)
    add, seen, emptied = live.add_step, [0], []

    def add_step(rows):
        add(rows)
        seen[0] += 1
        if seen[0] % 97 == 0:
            before = len(live._pending)
            live.encode_ahead(min_steps=50)
            emptied.append(not live._pending if before >= 50 else len(live._pending) == before)
    live.add_step = add_step
    try:
        result = fly_mission(load_mission("seed000_cassini_moving"), SimOptions(model="reduced", duration_s=3.0),
                             log_sink=live)
    finally:
        live.close()
    assert emptied and all(emptied)                   # each call encoded what was pending (>= 50)
    assert live.finish(result.log) is True
    log = read_flight_log(path)                       # the strict reader: footer, index, CRCs
    ref = path.parent / "reference.mcap"
    write_flight_log(result.log, ref)
    _assert_same_flight(log, read_flight_log(ref))
    ahead = [m for m in _messages(path) if m[0] != META_TOPIC]
    assert sorted(ahead) == sorted(m for m in _messages(ref) if m[0] != META_TOPIC)


def test_the_finished_live_log_is_indexed(finished):
    from mcap.data_stream import ReadDataStream
    from mcap.reader import make_reader
    from mcap.records import Chunk

    path, _flight = finished
    streamed = _messages(path)
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        st = summary.statistics
        assert st.message_count == len(streamed)
        per_topic = {}
        for topic, *_ in streamed:
            per_topic[topic] = per_topic.get(topic, 0) + 1
        assert {summary.channels[c].topic: n for c, n in st.channel_message_counts.items()} == per_topic
        assert st.channel_count == len(summary.channels) == len(per_topic)
        assert st.schema_count == len(summary.schemas)
        assert st.chunk_count == len(summary.chunk_indexes) > 1
        assert st.message_start_time == min(t for _, _, t, _ in streamed)
        assert st.message_end_time == max(t for _, _, t, _ in streamed)
        # the meta twice: at the start, and the final one at the log's last time
        metas = [(t, d) for topic, _, t, d in streamed if topic == META_TOPIC]
        assert len(metas) == 2 and metas[1][0] == st.message_end_time
        # the indexed reader, in log-time order, finds every message
        assert sum(1 for _ in reader.iter_messages()) == len(streamed)
        data = path.read_bytes()
        seen = 0
        for ci in summary.chunk_indexes:
            assert data[ci.chunk_start_offset] == 0x06                     # a Chunk record
            assert struct.unpack_from("<Q", data, ci.chunk_start_offset + 1)[0] + 9 == ci.chunk_length
            chunk = Chunk.read(ReadDataStream(io.BytesIO(data[ci.chunk_start_offset + 9:
                                                              ci.chunk_start_offset + ci.chunk_length])))
            assert chunk.uncompressed_size == ci.uncompressed_size
            assert len(chunk.data) == ci.compressed_size
            raw = _decompress(chunk)
            assert len(raw) == ci.uncompressed_size
            # each message index entry points at a message record of its channel and time
            total = 0
            for cid, off in ci.message_index_offsets.items():
                assert data[off] == 0x07                                   # a MessageIndex record
                (cid_read, nbytes) = struct.unpack_from("<HI", data, off + 9)
                assert cid_read == cid
                entries = struct.unpack_from(f"<{nbytes // 8}Q", data, off + 15)
                for t, rec_off in zip(entries[::2], entries[1::2]):
                    assert raw[rec_off] == 0x05
                    ch, _seq, log_time = struct.unpack_from("<HIQ", raw, rec_off + 9)
                    assert (ch, log_time) == (cid, t)
                    assert ci.message_start_time <= t <= ci.message_end_time
                total += len(entries) // 2
            seen += total
        assert seen == len(streamed)


def _decompress(chunk) -> bytes:
    if chunk.compression == "lz4":
        import lz4.frame

        return lz4.frame.decompress(chunk.data)
    if chunk.compression == "zstd":
        import zstandard

        return zstandard.ZstdDecompressor().decompress(chunk.data, max_output_size=chunk.uncompressed_size)
    return chunk.data


def test_a_live_log_never_finished_recovers_as_before(tmp_path):
    path = tmp_path / "flight.mcap"
    live, result = _fly(path, duration_s=12.0)        # closed, not finished: as a kill -9 leaves it
    with pytest.raises(LogError, match="truncated"):
        read_flight_log(path)
    log = read_flight_log(path, recover=True)
    rec = log.meta.pop("recovered")
    assert rec["bytes_used"] == rec["file_bytes"] == path.stat().st_size
    assert "test_warning" not in json.dumps(log.meta)          # only the meta of the start
    flight = result.log
    st = log.runs[0].channels["state"]
    assert np.array_equal(st["t_s"], flight.runs[0].channels["state"]["t_s"])
    assert log.runs[0].status == "completed"                   # end_run was logged
    assert np.array_equal(log.runs[0].channels["command"]["roll_rad"],
                          flight.runs[0].channels["command"]["roll_rad"], equal_nan=True)
    # finished later, it is the complete log
    assert live.finish(flight) is True
    assert read_flight_log(path).meta["warnings"][-1] == WARNINGS[0]


def test_a_finish_cut_short_still_recovers_every_row(finished, tmp_path):
    path, _flight = finished
    data = path.read_bytes()
    closed = read_flight_log(path)
    # cut inside the summary and inside the footer: the rows are all before them
    for cut in (len(data) - 3, len(data) - 30, len(data) - 200):
        p = tmp_path / f"cut{cut}.mcap"
        p.write_bytes(data[:cut])
        with pytest.raises(LogError, match="truncated"):
            read_flight_log(p)
        log = read_flight_log(p, recover=True)
        log.meta.pop("recovered")
        _assert_same_flight(log, closed)


def test_finish_refuses_a_flight_that_is_not_the_one_logged(tmp_path):
    path = tmp_path / "flight.mcap"
    live, result = _fly(path, duration_s=5.0)
    before = path.read_bytes()
    flight = result.log
    run = flight.runs[0]
    cols = run.channels["command"]
    shorter = {k: v[:-1] for k, v in cols.items()}
    run.channels["command"] = shorter
    assert live.finishable(flight) is not None and live.finish(flight) is False
    run.channels["command"] = cols
    run.status = "stopped"
    assert "status" in live.finishable(flight) and live.finish(flight) is False
    run.status = "completed"
    assert path.read_bytes() == before                 # refused: nothing appended
    assert live.finish(flight) is True
    assert live.finish(flight) is False                # once only
    _assert_same_flight(read_flight_log(path), _read_written(flight))


def _read_written(flight):
    buf = io.BytesIO()
    write_flight_log(flight, buf)
    buf.seek(0)
    return read_flight_log(buf)


def test_an_interrupt_inside_a_write_is_not_finished_in_place(tmp_path, monkeypatch):
    from uavguide.log import mcap_log

    path = tmp_path / "flight.mcap"
    live = LiveFlightLog(path, fsync=False, flush_interval_s=0.0)     # a chunk per step
    calls = [0]
    real = LiveFlightLog._chunk_bytes

    def interrupted(self):
        calls[0] += 1
        if calls[0] == 50:
            raise KeyboardInterrupt                    # Ctrl-C as a chunk is built, mid-flight
        return real(self)

    monkeypatch.setattr(mcap_log.LiveFlightLog, "_chunk_bytes", interrupted)
    result = fly_mission(load_mission("seed000_sinusoid"), SimOptions(model="reduced", duration_s=30.0),
                         log_sink=live)
    live.close()
    assert result.log.runs[0].status == "stopped"
    assert "interrupt" in live.finishable(result.log)
    assert live.finish(result.log) is False
    replace_flight_log(result.log, path, live)         # what uavguide sim then does
    _assert_same_flight(read_flight_log(path), _read_written(result.log))


def test_finish_refuses_a_file_replaced_behind_its_back(tmp_path):
    path = tmp_path / "flight.mcap"
    live, result = _fly(path, duration_s=3.0)
    path.unlink()
    write_flight_log(result.log, path)                 # another file at the same name
    before = path.read_bytes()
    assert live.finish(result.log) is False
    assert path.read_bytes() == before


# --------------------------------------------------------------------------- column-wise rows

def _write_row_texts(run, channel, fields, rows):
    """The row texts McapFlightWriter.write_row writes, for the rows as the FlightLog's arrays
    hold them (float64, NaN for None; bool for the boolean fields)."""
    cols = {}
    for i, f in enumerate(fields):
        vals = [r[i] for r in rows]
        if f in BOOL_FIELDS:
            cols[f] = np.array([bool(v) for v in vals], dtype=bool)
        else:
            cols[f] = np.array([math.nan if v is None else float(v) for v in vals], dtype=np.float64)
    buf = io.BytesIO()
    with McapFlightWriter(buf, compression="none") as w:
        for k in range(len(rows)):
            w.write_row(run, channel, {f: cols[f][k].item() for f in fields})
    buf.seek(0)
    from mcap.reader import make_reader

    return [m.data.decode() for _s, _c, m in make_reader(buf).iter_messages(log_time_order=False)]


@pytest.mark.parametrize("fields", [
    ("t_s", "a_m", "b_m", "roll_saturated"),
    ("t_s", "x", "singular", "y", "pitch_saturated"),
    ("t_s", "weird name \"q\"", "z"),
])
def test_column_wise_rows_are_the_texts_write_row_writes(fields):
    rng = np.random.default_rng(7)
    specials = [math.nan, math.inf, -math.inf, -0.0, 0.0, None, 3, True, np.float64(0.1), 1e16, 1e-5,
                5e-324, 1.7976931348623157e308, -2.5]
    n = 40
    cols = {}
    for i, f in enumerate(fields):
        if f == "t_s":
            cols[f] = [k / 60.0 for k in range(n)]
        elif f in BOOL_FIELDS:
            cols[f] = [bool(v) for v in rng.integers(0, 2, n)] if i % 2 else [None, 0, 1, True] * (n // 4)
        else:
            base = rng.normal(size=n).tolist()
            for j in range(0, n, 3):
                base[j] = specials[(j + i) % len(specials)]
            cols[f] = base
    rows = [tuple(cols[f][k] for f in fields) for k in range(n)]
    ch = _LiveChannel(0, "run \"1\"", "probe", fields)
    texts, _t = ch.encode_rows(tuple(rows))
    assert texts == _write_row_texts("run \"1\"", "probe", fields, rows)
    # constant columns, formatted once per batch: a constant, a constant -0.0, signed zeros mixed
    for const in ([4.0] * n, [-0.0] * n, [0.0, -0.0] * (n // 2), [math.nan] * n, [False] * n):
        rows_c = [(k / 60.0,) + (const[k],) * (len(fields) - 1) for k in range(n)]
        rows_c = [tuple(bool(v) if f in BOOL_FIELDS else v for f, v in zip(fields, r)) for r in rows_c]
        texts, _t = ch.encode_rows(tuple(rows_c))
        assert texts == _write_row_texts("run \"1\"", "probe", fields, rows_c), const[:2]
    # one row, and a row of the wrong width
    texts, _t = ch.encode_rows((rows[5],))
    assert texts == _write_row_texts("run \"1\"", "probe", fields, [rows[5]])
    with pytest.raises(LogError, match="a row of"):
        ch.encode_rows((rows[0], rows[1][:-1]))


def test_shared_t_s_texts_are_reused_only_for_the_same_objects():
    a = _LiveChannel(0, "r", "state", ("t_s", "x"))
    b = _LiveChannel(1, "r", "other", ("t_s", "y"))
    t = [k / 60.0 for k in range(10)]
    rows_a = tuple((tk, 1.5) for tk in t)
    _texts_a, shared = a.encode_rows(rows_a)
    texts_b, (_col, t_texts) = b.encode_rows(tuple((tk, 2.5) for tk in t), shared)
    assert t_texts is shared[1]                         # the very same t_s objects: reused
    assert texts_b == _write_row_texts("r", "other", ("t_s", "y"), [(tk, 2.5) for tk in t])
    # equal values, other objects (-0.0 == 0.0): formatted anew, so -0.0 stays -0.0
    other = [-0.0] + [float(repr(tk)) + 0.0 for tk in t[1:]]
    texts_c, (_col, t_texts) = b.encode_rows(tuple((tk, 2.5) for tk in other), shared)
    assert t_texts is not shared[1]
    assert texts_c[0].startswith('{"run":"r","t_s":-0.0,')
