# Macro-mini system (analysis only): a 2R macro arm (primary, q) carrying a 2R mini arm whose
# joints are analysed as the secondary coordinates p, as in the paper's section 2.1.
name: macro_mini
model:
  urdf: ../../models/macro_mini.urdf
  secondary_joints: [mini_joint1, mini_joint2]
  end_effector:
    frame: tip
    components: [x, y]
task:
  start: [0.3, 0.6]
