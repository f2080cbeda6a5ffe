# Kinova Jaco 2 (example-robot-data's 6-DOF j2s6s200, fingers fixed) on a 120 kg free-floating
# microsatellite, 6-DOF base: a slow arm (0.63 to 0.84 rad/s joint speed limits) that should
# move the satellite as little as possible.
name: kinova_free_floating
model:
  robot: kinova
  base:
    type: free
    dofs: spatial
    body:
      mass: 120.0
      com: [0.0, 0.0, 0.0]
      inertia: [12.0, 14.0, 10.0]
      mount: {xyz: [0.3, 0.0, 0.4], rpy: [0.0, 0.0, 0.0]}
  end_effector: j2s6s200_end_effector
task:
  duration: 6.0
  start: [0.0, 2.9, 1.3, 0.0, 2.0, 0.0]
  goal: [1.2, 2.4, 1.8, 0.6, 2.5, 0.5]
objective:
  base_motion: 1.0
  effort: 1.0e-2
