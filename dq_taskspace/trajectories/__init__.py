"""Trajectories: desired pose x_d(t), body twist ω̂_d(t) and its derivative Ω̂_d(t).

- :mod:`~dq_taskspace.trajectories.trajectory`: the Cartesian kinds (pose, line, circle,
  figure8) with consistent pose / twist / twist derivative;
- :mod:`~dq_taskspace.trajectories.segments`: a scenario's segments joined in pose and velocity;
- :mod:`~dq_taskspace.trajectories.joint_route`: the joint-space route to a pose target (IK,
  the time-scaled joint path, the screw check).

(Formerly ``dq_taskspace.reference``, kept as a deprecated alias for one release.)
"""
