"""The Foxglove layout (docs/foxglove/uavguide.json) names only what a ``uavguide sim`` log has.

The layout is read as plain JSON here (every topic it names: panel topic keys, followed
topics, plot paths) and the log with the ``mcap`` package's reader.
"""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys

import pytest
from mcap.reader import make_reader
from foxglove_kit import LAYOUT, layout_topics
from repo_paths import ROOT

def _panels(node):
    if isinstance(node, dict):
        if node.get("type") == "panel":
            yield node
        for v in node.values():
            yield from _panels(v)
    elif isinstance(node, list):
        for v in node:
            yield from _panels(v)


@pytest.fixture(scope="module")
def sim_log(tmp_path_factory):
    out = tmp_path_factory.mktemp("sim")
    p = subprocess.run([sys.executable, "-m", "uavguide.cli.main", "sim", "circle_wind", "--model", "reduced",
                        "--duration", "4", "--out", str(out), "--no-progress"],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    with open(out / "flight.mcap", "rb") as fh:
        reader = make_reader(fh)
        channels = {ch.topic: reader.get_summary().schemas[ch.schema_id].name
                    for ch in reader.get_summary().channels.values()}
        frames = set()
        fh.seek(0)
        for _, ch, m in make_reader(fh).iter_messages(topics=[t for t, s in channels.items()
                                                              if s == "foxglove.FrameTransform"]):
            d = json.loads(m.data)
            frames |= {d["parent_frame_id"], d["child_frame_id"]}
    return channels, frames


def test_every_topic_and_frame_of_the_layout_is_in_a_sim_log(sim_log):
    channels, frames = sim_log
    layout = json.loads(LAYOUT.read_text())
    topics = layout_topics(layout)
    assert topics == {"/uavguide/main/location", "/uavguide/main/path_geojson", "/uavguide/main/scene",
                      "/uavguide/main/state", "/uavguide/main/command", "/uavguide/main/diagnostics"}
    missing = topics - set(channels)
    assert not missing, f"the layout names topics the log does not have: {sorted(missing)}"
    kinds = {p["panelType"]: p["config"] for p in _panels(layout)}
    assert set(kinds) == {"Map", "ThreeDee", "Plot"}
    assert channels[kinds["Map"]["followTopic"]] == "foxglove.LocationFix"
    three_d = kinds["ThreeDee"]
    assert {three_d["followTf"], three_d["fixedFrame"]} <= frames == {"map", "main/aircraft"}
    assert three_d["enuFrameId"] == "map"
    assert all(channels[t] == "foxglove.SceneUpdate" for t in three_d["topics"])
    geojson = [t for t in topics if channels[t] == "foxglove.GeoJSON"]
    assert geojson == ["/uavguide/main/path_geojson"]
    # the plotted fields are fields of those channels' rows
    plots = [s["value"] for p in _panels(layout) if p["panelType"] == "Plot" for s in p["config"]["paths"]]
    assert sorted(plots) == ["/uavguide/main/command.roll_rad", "/uavguide/main/diagnostics.tracking_error",
                             "/uavguide/main/state.roll_rad"]
    from uavguide.log.record import COMMAND_FIELDS, DIAGNOSTIC_FIELDS, STATE_FIELDS

    fields = {"state": STATE_FIELDS, "command": COMMAND_FIELDS, "diagnostics": DIAGNOSTIC_FIELDS}
    for v in plots:
        ch, field = v.rsplit("/", 1)[1].split(".")
        assert field in fields[ch]


def test_the_layout_file_is_what_the_script_builds():
    pytest.importorskip("foxglove.layouts", reason="foxglove-sdk is not installed (pip install foxglove-sdk)")
    spec = importlib.util.spec_from_file_location("foxglove_layout", ROOT / "scripts" / "foxglove_layout.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert LAYOUT.read_text() == mod.layout_json("main"), "run: python scripts/foxglove_layout.py"
    assert set(mod.layout_topics("main").values()) >= layout_topics(json.loads(LAYOUT.read_text()))
