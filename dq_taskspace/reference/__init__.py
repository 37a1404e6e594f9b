"""References: desired pose x_d(t), body twist ω̂_d(t) and its derivative Ω̂_d(t)."""
