"""A pymavlink message as a JSON-able dict, for the log's raw MAVLink channels.

:func:`message_fields` gives ``{field name: value}`` in the message's own field order
(extension fields included, ``mavpackettype`` left out):

* integers and strings as they are (pymavlink has already decoded ``char[]`` fields and
  stripped their trailing NULs);
* floats as floats, except **NaN -> None** (the log writes it as ``null``); +/-inf stay
  floats, which the log writes as ``1e999`` / ``-1e999`` (its documented encoding,
  :mod:`uavguide.log.mcap_log`);
* ``bytes``/``bytearray`` (a BAD_DATA message's data, an unknown message's payload) as a
  lowercase hex string;
* arrays (``q``, ``data``, ``payload``, ...) as lists, with the same rules per element.

Logged as the ``fields`` object of a ``mavlink_in``/``mavlink_out`` row, each field is a
plottable ``fields.<name>`` path in Foxglove (e.g. ``/uavguide/main/mavlink_in.fields.roll``).
The cost is bounded by the message: at most 255 payload bytes, so a few hundred values; it
reads the attributes directly (no ``to_dict()``), about 2 us for a typical message.
"""

from __future__ import annotations

from typing import Any


def _value(v: Any) -> Any:
    t = type(v)
    if t is int or t is str:
        return v
    if t is float:
        return None if v != v else v
    if t is bytes or t is bytearray:
        return v.hex()
    if t is list or t is tuple:
        return [_value(x) for x in v]
    if v is None or t is bool:
        return v
    if isinstance(v, (bytes, bytearray, memoryview)):
        return bytes(v).hex()
    if isinstance(v, float):
        f = float(v)
        return None if f != f else f
    if isinstance(v, int):
        return int(v)
    if isinstance(v, (list, tuple)):
        return [_value(x) for x in v]
    return str(v)          # anything else (a dialect's odd type): its text, never a crash


def message_fields(msg) -> dict[str, Any]:
    """The fields of a pymavlink message as a JSON-able dict (see the module docstring);
    ``{}`` for an object that is not a message."""
    names = getattr(msg, "_fieldnames", None)
    if names is None:
        return {}
    out: dict[str, Any] = {}
    for name in names:
        try:
            v = getattr(msg, name)
        except AttributeError:
            continue
        t = type(v)
        if t is int or t is str:           # the common case, inline
            out[name] = v
        elif t is float:
            out[name] = None if v != v else v
        else:
            out[name] = _value(v)
    return out


__all__ = ["message_fields"]
