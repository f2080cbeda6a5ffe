# Long-reach manipulator: a UR5-like 6R arm on the tip of a flexible boom, modelled as a 6-DOF
# visco-elastic base (translational springs 2e5 N/m, rotational 4e4 N m/rad), under gravity.
name: long_reach_6r
model:
  urdf: ../../models/long_reach_6r.urdf
  base:
    type: flexible
    dofs: spatial
    stiffness: [2.0e5, 2.0e5, 2.0e5, 4.0e4, 4.0e4, 4.0e4]
    damping: [200.0, 200.0, 200.0, 40.0, 40.0, 40.0]
  end_effector: tool0
  gravity: [0.0, 0.0, -9.81]
task:
  duration: 3.0
  start: [0.0, -1.2, 1.5, -1.9, -1.5708, 0.0]
  goal: [0.8, -1.0, 1.2, -1.8, -1.5708, 0.3]
