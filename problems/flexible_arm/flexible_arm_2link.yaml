# Flexible-arm manipulator: two links, each a chain of three rigid segments joined by virtual
# elastic joints (lumped model of Yoshikawa and Hosoda). Joint stiffness k = EI / segment length:
# link 1 EI = 40 N m^2 over 0.8/3 m -> 150 N m/rad; link 2 EI = 15 N m^2 over 0.2 m -> 75 N m/rad.
name: flexible_arm_2link
model:
  urdf: ../../models/flexible_arm_2link.urdf
  passive_joints:
    - {name: link1_flex1, stiffness: 150.0, damping: 0.05}
    - {name: link1_flex2, stiffness: 150.0, damping: 0.05}
    - {name: link2_flex1, stiffness: 75.0, damping: 0.02}
    - {name: link2_flex2, stiffness: 75.0, damping: 0.02}
  end_effector:
    frame: tip
    components: [x, y]
task:
  duration: 2.0
  start: [0.0, 0.0]
  goal: [0.8, 0.6]
