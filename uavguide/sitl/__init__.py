"""The built-in simulated vehicle (SITL): an aircraft model behind a MAVLink endpoint that
answers like ArduPlane or PX4, and the launcher that runs it in its own process.

``server`` (:class:`~uavguide.sitl.server.SitlVehicle`: the connection, dispatching, the run loop,
``uavguide sitl``), ``vehicle`` (modes, attitude targets, the aircraft), ``streams`` (what is sent
at which rate, the encoders), ``missions`` and ``params`` (the mission and parameter protocols),
``faults`` and ``fault_check`` (fault injection and the fault-matrix checker), ``launcher`` (its own
process).  Nothing is imported here, so that starting the launcher does not load the simulator."""
