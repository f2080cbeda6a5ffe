# A free final time: the same motion as flexible_2r, in anything between 1 and 4 s, trading
# time against effort while leaving no vibration.
name: flexible_2r_free_time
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
  duration: {min: 1.0, max: 4.0}
  start: [0.0, 0.0]
  goal: [1.5707963267948966, -1.0471975511965976]
objective:
  residual_vibration: 1.0
  effort: 1.0e-3
  time: 1.0e-3          # per second of motion
limits:
  torque: 5.0
