# A planar 3R arm in a vertical plane whose middle joint is free (no actuator, no spring),
# under gravity along -y: the passive coordinate is joint2.
name: free_joint_3r
model:
  urdf: ../../models/free_joint_3r.urdf
  passive_joints:
    - {name: joint2, stiffness: 0.0, damping: 0.0}
  end_effector:
    frame: tip
    components: [x, y]
  gravity: [0.0, -9.81, 0.0]
task:
  duration: 3.0
  start: [-1.5707963267948966, 0.0]   # hanging straight down, at rest
  goal: [-1.2, 0.0]
  passive_goal: {p: [-0.3707963267948966]}   # links 2-3 hanging straight down again, at rest
objective:
  effort: 1.0
transcription: {method: hermite-simpson, intervals: auto}
