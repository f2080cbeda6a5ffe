# A task-space goal: bring the tip of the 2R arm on its flexible base to (0.3, 0.8) m in the
# world frame, whatever the joint angles, and leave the base still. The tip must be there with
# the base as it really is at T (deflected or not), which the replay checks.
name: flexible_2r_task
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
  goal: {position: [0.3, 0.8, 0.0]}   # z is not among the components: ignored
  goal_tolerance: 1.0e-6
objective:
  residual_vibration: 1.0
  effort: 1.0e-3
limits:
  torque: 5.0
