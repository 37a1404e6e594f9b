"""Simulators: the arm under Pinocchio forward dynamics, and the paper's free rigid body."""
