# Spatial free-floating space manipulator: a Panda-like 7-DOF arm on a 200 kg satellite with all
# six base dofs free (zero gravity). n = 7 > m = 6: a one-dimensional reaction null space; the
# attitude-only null space (the paper's m = 3 case) is four-dimensional.
name: spatial_7dof
model:
  urdf: ../../models/spatial_7dof_satellite.urdf
  base:
    type: free
    dofs: spatial
  end_effector: tip
task:
  duration: 6.0
  start: [0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8]
  goal: [0.4, -0.1, 0.3, -1.7, 0.2, 1.7, 0.6]
objective:
  base_motion: {base_yaw: 1.0, base_pitch: 1.0, base_roll: 1.0}   # attitude rates squared
  effort: 1.0e-2   # lighter weights let the 0.7 kg wrist spin as a reaction wheel, off the grid
