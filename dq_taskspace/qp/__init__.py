"""The torque QP: joint torques τ from a desired body-twist derivative, M q̈ + h = τ, limits."""
