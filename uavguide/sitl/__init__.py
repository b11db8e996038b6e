"""The built-in simulated vehicle (SITL): an aircraft model behind a MAVLink endpoint that
answers like ArduPlane or PX4, and the launcher that runs it in its own process."""
