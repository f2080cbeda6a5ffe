# The paper's m = 3 case: a 7-DOF arm on a free-floating 6-DOF satellite, moving without
# turning the satellite (the base translates freely, its attitude stays put). The goal is where
# the attitude-only reactionless law (30) with the constant xi = (0.4, 0.3, -0.3, 0.4, 0.3,
# -0.2, 0.3) rad/s takes the arm from the start in 1 s: reachable without any attitude change.
name: spatial_7dof_attitude
model:
  urdf: ../../models/spatial_7dof_satellite.urdf
  base:
    type: free
    dofs: spatial
  end_effector: tip
task:
  duration: 4.0
  start: [0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8]
  goal: [-0.01586127, -0.17891143, 0.01116261, -1.55145412, 0.2599434, 1.61766084, 1.10890404]
objective:
  base_attitude: 1.0e+6                                           # attitude change at T
  base_motion: {base_yaw: 1.0e+3, base_pitch: 1.0e+3, base_roll: 1.0e+3}   # and on the way
  effort: 1.0e-2
