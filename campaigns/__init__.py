"""Shipped example campaigns (package data; the YAML files are the content): uavguide campaign NAME."""
