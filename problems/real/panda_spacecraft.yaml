# Franka Panda (example-robot-data, its gripper locked open 1 cm: the mimic finger follows) on
# a 500 kg free-floating spacecraft, 6-DOF base. The arm moves its hand across the spacecraft's
# top face while leaving the spacecraft's attitude as undisturbed as possible (the attitude at
# T, and its rates on the way); the base translates freely.
name: panda_spacecraft
model:
  robot: panda
  locked_joints: {panda_finger_joint1: 0.01}
  base:
    type: free
    dofs: spatial
    body:
      mass: 500.0                                   # kg
      com: [0.0, 0.0, 0.0]
      inertia: [180.0, 200.0, 150.0]                # kg m^2 about the COM
      mount: {xyz: [0.5, 0.0, 0.7], rpy: [0.0, 0.0, 0.0]}   # the Panda's base on the top face
  end_effector: panda_hand_tcp
task:
  duration: 4.0
  start: [0.0, -0.785398, 0.0, -2.356194, 0.0, 1.570796, 0.785398]   # the package's "default"
  goal: [0.8, -0.3, 0.3, -1.8, 0.2, 1.9, 0.5]
objective:
  base_attitude: 1.0e+4                                                     # attitude change at T
  base_motion: {base_yaw: 100.0, base_pitch: 100.0, base_roll: 100.0}       # and on the way
  effort: 1.0e-2
