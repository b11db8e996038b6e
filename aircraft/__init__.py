"""Shipped JSBSim aircraft models (package data)."""
