# The base is already vibrating when the motion starts (deflected by 0.02 rad, at rest): the
# plan must move the arm and stop the base's vibration by the end.
name: flexible_2r_vibrating
model:
  urdf: ../../models/flexible_base_2r.urdf
  base:
    type: flexible
    dofs: [yaw]
    stiffness: 200.0
    damping: 0.5
  end_effector:
    frame: tip
    components: [x, y]
task:
  duration: 2.0
  start: [0.0, 0.0]
  goal: [1.5707963267948966, -1.0471975511965976]
  passive_start: {p: {base_yaw: 0.02}, pd: [0.0]}
objective:
  residual_vibration: 1.0
  effort: 1.0e-3
limits:
  torque: 5.0
