"""message_fields: a pymavlink message as a JSON-able dict, and the structured raw-MAVLink rows
of the log (checked with pymavlink's own to_dict, json and the mcap package's reader)."""

from __future__ import annotations

import io
import json
import math

from mcap.reader import make_reader
from pymavlink.dialects.v20 import ardupilotmega as mav

from uavguide.log.mavlink_fields import message_fields
from uavguide.log.mcap_log import McapFlightWriter, read_flight_log, run_topic


def _parsed(msg, link):
    """The message as a receiver gets it (pymavlink's parse of its packet)."""
    return mav.MAVLink(None).parse_char(bytes(msg.pack(link)))


def test_fields_are_pymavlinks_to_dict_with_the_logs_encoding():
    link = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    msgs = [_parsed(m, link) for m in (
        link.attitude_encode(1000, 0.5, -0.25, math.nan, 0.0, math.inf, -math.inf),
        link.statustext_encode(2, b"EKF variance"),
        link.set_attitude_target_encode(9, 1, 1, 7, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, 0.5),
        link.encapsulated_data_encode(7, list(range(253))),
        link.param_value_encode(b"RLL2SRV_P", 0.75, 9, 400, 12),
    )]
    for m in msgs:
        want = m.to_dict()
        del want["mavpackettype"]
        got = message_fields(m)
        assert list(got) == list(want)                      # every field, in the message's order
        for k, v in want.items():
            if isinstance(v, float) and math.isnan(v):
                assert got[k] is None, k                   # NaN -> null
            else:
                assert got[k] == v, k
    att = message_fields(msgs[0])
    assert att["yaw"] is None and att["pitchspeed"] == math.inf and att["yawspeed"] == -math.inf
    assert message_fields(msgs[1])["text"] == "EKF variance"
    assert message_fields(msgs[3])["data"] == list(range(253))
    bad = mav.MAVLink_bad_data(bytearray(b"\xfd\x00\xff"), "invalid MAVLink prefix")
    assert message_fields(bad) == {"data": "fd00ff", "reason": "invalid MAVLink prefix"}
    assert message_fields(object()) == {}
    # JSON-able (the infinities as the log writes them: 1e999)
    json.dumps(message_fields(msgs[2]), allow_nan=False)


def test_the_log_holds_fields_as_an_object_and_reads_it_back_as_dicts():
    link = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    msgs = [_parsed(link.attitude_encode(1000 + k, 0.1 * k, -0.2, math.nan, 0.0, math.inf, 0.5), link)
            for k in range(3)]
    buf = io.BytesIO()
    with McapFlightWriter(buf, compression="none") as w:
        w.write_meta({"mission": "m"}, {"type": "line"})
        for k, m in enumerate(msgs):
            w.write_row("main", "mavlink_in", {"t_s": 0.1 * k, "msg_id": m.get_msgId(), "type": m.get_type(),
                                               "fields": message_fields(m)})
    buf.seek(0)
    rows = [(sch, json.loads(msg.data)) for sch, ch, msg in make_reader(buf).iter_messages(
        topics=[run_topic("main", "mavlink_in")])]
    assert len(rows) == 3
    schema, first = rows[0]
    assert schema.name == "uavguide.MavlinkIn"
    assert isinstance(first["fields"], dict)                 # a nested object: fields.roll plots
    assert first["fields"]["roll"] == 0.0 and first["fields"]["yaw"] is None
    assert first["fields"]["pitchspeed"] == math.inf         # written as 1e999
    assert rows[2][1]["fields"]["roll"] == msgs[2].roll
    buf.seek(0)
    col = read_flight_log(buf).run("main").channels["mavlink_in"]["fields"]
    assert col.dtype == object and col.shape == (3,)
    assert [d["time_boot_ms"] for d in col] == [1000, 1001, 1002]
    assert col[1]["roll"] == msgs[1].roll and col[1]["yaw"] is None
