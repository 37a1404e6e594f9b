"""Geometry: quaternion and unit-dual-quaternion algebra (conventions in :mod:`.dualquat`)."""
