"""MAVLink at the edge: telemetry decoding, attitude-target encoding, autopilot profiles,
the companion daemon and the simulated vehicle."""
