"""Build the Foxglove layout of uavguide logs, ``docs/foxglove/uavguide.json``.

    python scripts/foxglove_layout.py            # (re)write docs/foxglove/uavguide.json
    python scripts/foxglove_layout.py --check    # exit 1 if the file is not what it builds
    python scripts/foxglove_layout.py --run a --out my_layout.json   # for the run "a"

The layout is made with the layouts API of foxglove-sdk (``pip install foxglove-sdk``,
``foxglove.layouts``); the topic and frame names come from uavguide itself
(:func:`uavguide.log.mcap_log.run_topic`, :func:`uavguide.log.foxglove.aircraft_frame`), so the
layout stays in step with the log.  Panels:

* Map: the run's LocationFix track and the planned path (GeoJSON), following the aircraft;
* 3-D: the scene (path and aircraft model) in the ENU ``map`` frame, following the aircraft
  frame ``<run>/aircraft`` (position only, so the horizon stays level);
* Plot: the law's tracking error e (``diagnostics.tracking_error``);
* Plot: roll, command against state (``command.roll_rad``, ``state.roll_rad``).

A single-run flight (``uavguide fly`` always, ``uavguide sim`` with one ``initial_state``) is
the run ``main``, the default.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from uavguide.log.foxglove import MAP_FRAME, PATH_COLOR_HEX, aircraft_frame  # noqa: E402
from uavguide.log.mcap_log import run_topic  # noqa: E402

DEFAULT_OUT = ROOT / "docs" / "foxglove" / "uavguide.json"


def layout_topics(run: str = "main") -> dict[str, str]:
    """What the layout shows -> the topic it reads, for ``run``."""
    return {name: run_topic(run, channel) for name, channel in (
        ("location", "location"), ("path_geojson", "path_geojson"), ("scene", "scene"),
        ("transform", "transform"), ("state", "state"), ("command", "command"),
        ("diagnostics", "diagnostics"))}


def build_layout(run: str = "main"):
    """The layout as a ``foxglove.layouts.Layout``."""
    import foxglove.layouts as fl

    t = layout_topics(run)
    frame = aircraft_frame(run)
    map_panel = fl.MapPanel(
        title=f"map: track and planned path ({run})",
        config=fl.MapConfig(
            layer="map", zoom_level=17, follow_topic=t["location"],
            topic_colors={t["location"]: "#00b0ff", t["path_geojson"]: PATH_COLOR_HEX},
            topic_config={t["location"]: fl.MapTopicSettings(history_mode="previous", point_display_mode="dot",
                                                             point_size=3)}))
    scene_panel = fl.ThreeDeePanel(
        title=f"3-D: path and aircraft ({run})",
        config=fl.ThreeDeeConfig(
            follow_tf=frame, fixed_frame=MAP_FRAME, follow_mode="follow-position", enu_frame_id=MAP_FRAME,
            camera_state=fl.ThreeDeeCameraState(distance=60.0, perspective=True, phi=60.0, theta_offset=45.0),
            topics={t["scene"]: fl.BaseRendererSceneUpdateTopicSettings(visible=True)},
            transforms=fl.BaseRendererTransforms(show_label=True, axis_size=2.0),
            layers={"grid": fl.BaseRendererGridLayerSettings(instance_id="grid", visible=True, frame_id=MAP_FRAME,
                                                            size=400.0, divisions=40)}))
    error_plot = fl.PlotPanel(
        title="tracking error e (the law's, in path units)",
        config=fl.PlotConfig(paths=[fl.PlotSeries(value=f"{t['diagnostics']}.tracking_error",
                                                  label="tracking error e", timestamp_method="receiveTime")],
                             show_legend=True, y_axis_label="e"))
    roll_plot = fl.PlotPanel(
        title="roll: command and state (rad)",
        config=fl.PlotConfig(paths=[
            fl.PlotSeries(value=f"{t['command']}.roll_rad", label="roll command (rad)",
                          timestamp_method="receiveTime"),
            fl.PlotSeries(value=f"{t['state']}.roll_rad", label="roll (rad)", timestamp_method="receiveTime")],
            show_legend=True, y_axis_label="rad"))
    return fl.Layout(content=fl.SplitContainer(direction="row", items=[
        fl.SplitItem(proportion=1.2, content=fl.SplitContainer(direction="column", items=[
            fl.SplitItem(content=map_panel), fl.SplitItem(content=scene_panel)])),
        fl.SplitItem(proportion=1.0, content=fl.SplitContainer(direction="column", items=[
            fl.SplitItem(content=error_plot), fl.SplitItem(content=roll_plot)])),
    ]))


def layout_json(run: str = "main") -> str:
    """The layout file's text: the SDK's JSON, indented."""
    return json.dumps(json.loads(build_layout(run).to_json()), indent=2) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--run", default="main", help="run name (default main)")
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT, help=f"layout file (default {DEFAULT_OUT.relative_to(ROOT)})")
    ap.add_argument("--check", action="store_true", help="exit 1 if --out is not what this builds")
    args = ap.parse_args(argv)
    try:
        text = layout_json(args.run)
    except ImportError:
        print("error: foxglove-sdk is not installed (pip install foxglove-sdk)", file=sys.stderr)
        return 2
    if args.check:
        same = args.out.exists() and args.out.read_text() == text
        print(f"{args.out}: {'up to date' if same else 'differs from what scripts/foxglove_layout.py builds'}")
        return 0 if same else 1
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
