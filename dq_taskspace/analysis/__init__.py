"""Analysis of runs: tracking metrics and the end effector's swept volume."""
