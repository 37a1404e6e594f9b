"""Deprecated package: the references (trajectories, a scenario's segments, the joint route)
moved to :mod:`dq_taskspace.trajectories`; each module of this package is an alias kept for one
release (it warns and re-exports the new module's names)."""
