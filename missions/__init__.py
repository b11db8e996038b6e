"""Shipped example missions (package data; the YAML files are the content)."""
