"""Robots: TOML specs -> reduced Pinocchio models; the State (pose, twist, J, M, h) at (q, v)."""
