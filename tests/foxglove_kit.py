"""The shipped Foxglove layout (docs/foxglove/uavguide.json) and the topics it names: shared by
the layout's own tests (tests/log/test_foxglove_layout.py) and the flight-log tests that check a
real flight's log feeds every panel (tests/link/test_fly_logs.py)."""

from __future__ import annotations

from repo_paths import ROOT

LAYOUT = ROOT / "docs" / "foxglove" / "uavguide.json"


def _strings(node):
    """Every string in the layout, dict keys included."""
    if isinstance(node, dict):
        for k, v in node.items():
            yield k
            yield from _strings(v)
    elif isinstance(node, list):
        for v in node:
            yield from _strings(v)
    elif isinstance(node, str):
        yield node


def _topic(path: str) -> str:
    """A topic or a message path (``/topic.field.sub``) -> the topic (no '.' in a channel name)."""
    head, _, tail = path.rpartition("/")
    return head + "/" + tail.split(".", 1)[0]


def layout_topics(layout: dict) -> set[str]:
    return {_topic(s) for s in _strings(layout) if s.startswith("/")}
