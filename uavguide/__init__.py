"""uavguide: guiding-vector-field guidance for small fixed-wing UAVs.

Importing the package has no side effects: no I/O, no clock, no network.
"""

__version__ = "0.1.0"
