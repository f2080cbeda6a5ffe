# Unitree Z1 (example-robot-data, its gripper locked closed) on a planar air-bearing testbed:
# a 40 kg floating platform free in x, y and yaw on a granite table, gravity normal to the
# table (carried by the bearing, it loads the arm's joints). The arm swings its hand round
# while disturbing the platform as little as possible.
name: z1_air_bearing
model:
  robot: z1
  locked_joints: [jointGripper]
  base:
    type: free
    dofs: planar
    body:
      mass: 40.0
      com: [0.0, 0.0, -0.1]
      inertia: [1.2, 1.2, 1.5]
      mount: {xyz: [0.15, 0.0, 0.05], rpy: [0.0, 0.0, 0.0]}
  end_effector: gripperStator
  gravity: [0.0, 0.0, -9.81]
task:
  duration: 3.0
  start: [0.0, 0.8, -1.2, 0.3, 0.0, 0.0]
  goal: [1.2, 1.4, -1.6, 0.0, 0.5, 0.8]
objective:
  base_motion: 100.0   # the holding torques against gravity dominate the effort term
  effort: 1.0e-2
