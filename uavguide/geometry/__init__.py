"""Frames, rotations, angle wrapping and geodesy. Pure: numpy and math only."""
