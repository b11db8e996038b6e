"""Simulated aircraft (reduced-order, unicycle; JSBSim later) and the simulation loop."""
