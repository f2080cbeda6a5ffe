# Planar free-floating space manipulator: a 40 kg satellite (free in x, y, yaw) carrying a 3R arm.
# Reference problem P1: rest-to-rest from q = 0 to (pi/3, -pi/4, pi/6) in 5 s, disturbing the
# satellite's attitude as little as possible.
name: planar_3r
model:
  urdf: ../../models/planar_3r_satellite.urdf
  base:
    type: free
    dofs: planar            # base_x, base_y, base_yaw
  end_effector:
    frame: tip
    components: [x, y]      # the planar task: tip position
task:
  duration: 5.0
  start: [0.0, 0.0, 0.0]
  goal: [1.0471975511965976, -0.7853981633974483, 0.5235987755982988]
objective:
  base_motion: {base_yaw: 1.0}   # integral of the satellite's yaw rate squared
  effort: 1.0e-3
limits:
  torque: 10.0
