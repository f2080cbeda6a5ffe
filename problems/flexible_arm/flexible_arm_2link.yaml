# Flexible-arm manipulator: two links, each two rigid segments joined at mid-span by a virtual
# elastic joint (lumped model of Yoshikawa and Hosoda). With these stiffnesses the arm's two
# bending modes are at about 1.5 and 8.7 Hz (straight arm); the default grid (auto, from 52
# intervals) is refined where the replay shows the 8.7 Hz mode unresolved.
name: flexible_arm_2link
model:
  urdf: ../../models/flexible_arm_2link.urdf
  passive_joints:
    - {name: link1_flex, stiffness: 40.0, damping: 0.1}    # N m/rad, N m s/rad
    - {name: link2_flex, stiffness: 15.0, damping: 0.02}
  end_effector:
    frame: tip
    components: [x, y]
task:
  duration: 2.0
  start: [0.0, 0.0]
  goal: [0.8, 0.6]
objective:
  residual_vibration: 1.0   # elastic energy left at T with the arm locked at the goal
  effort: 1.0e-3
transcription: {method: hermite-simpson, intervals: auto}
