"""Guidance laws. Each law is a small object with explicit time: ``step(state) -> GuidanceOutput``.

The core is pure: numpy and math only, no I/O, no clock (time arrives in the
state).  See ``uavguide.guidance.base`` for the interface.
"""
