"""Controllers: State + Reference -> Law -> torque QP -> τ, once per control period."""
