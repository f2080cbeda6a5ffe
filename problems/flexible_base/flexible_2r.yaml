# The paper's experiment: a 2R arm on a 1-DOF rotational flexible base (spring K = 200 N m/rad,
# damper D = 0.5 N m s/rad about z). Reference problem P2: rest-to-rest from (0, 0) to
# (pi/2, -pi/3) in 2 s.
name: flexible_2r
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
objective:
  residual_vibration: 1.0        # base energy left at T with the arm locked at the goal
  effort: 1.0e-3
limits:
  torque: 5.0
