# Reference problem P3 (planner bench peers, planner only): the 7-DOF arm on a free 6-DOF
# satellite with a reactionless-reachable goal (the attitude-only law's end point, as in
# problems/free_floating/spatial_7dof_attitude.yaml). trapezoidal, intervals auto (from 52).
name: p3_spatial_7dof
model:
  urdf: ../../models/spatial_7dof_satellite.urdf
  base: {type: free, dofs: spatial}
  end_effector: tip
task:
  duration: 4.0
  start: [0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8]
  goal: [-0.01586127, -0.17891143, 0.01116261, -1.55145412, 0.2599434, 1.61766084, 1.10890404]
objective:
  base_attitude: 1.0e+6
  base_motion: {base_yaw: 1.0e+3, base_pitch: 1.0e+3, base_roll: 1.0e+3}
  effort: 1.0e-2
transcription: {method: trapezoidal, intervals: auto}   # 3x cheaper per iteration than Hermite-Simpson here
