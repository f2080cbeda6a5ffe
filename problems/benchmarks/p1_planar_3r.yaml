# Reference problem P1 (planner bench peers): the planar free-floating 3R. Base: 40 kg,
# Izz 6.67 kg m^2, free in x, y, yaw, at rest. Arm: 3R at (0.5, 0), links 1.0/1.0/0.5 m,
# 4/3/2 kg. Rest-to-rest from q = 0 to (pi/3, -pi/4, pi/6) in 5 s, |tau| <= 10 N m, minimizing
# the integral of (yaw rate^2 + 1e-3 |tau|^2). Intervals auto; the peers' grid: 50 uniform.
# Zero gravity.
name: p1_planar_3r
model:
  urdf: ../../models/planar_3r_satellite.urdf
  base: {type: free, dofs: planar}
  end_effector: {frame: tip, components: [x, y]}
task:
  duration: 5.0
  start: [0.0, 0.0, 0.0]
  goal: [1.0471975511965976, -0.7853981633974483, 0.5235987755982988]
  rest: velocity          # the peers cannot impose end accelerations
objective:
  base_motion: {base_yaw: 1.0}
  effort: 1.0e-3
limits: {torque: 10.0, velocity: none}   # as the reference problem: no joint velocity limit
transcription: {method: hermite-simpson, intervals: auto}
