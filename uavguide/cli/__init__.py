"""Thin command-line entry points over library functions."""
