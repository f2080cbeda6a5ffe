# Reference problem P2 (planner bench peers): 2R on a flexible rotational base. Base: one
# passive rotation about z, inertia 2.0 kg m^2, K = 200 N m/rad, D = 0.5 N m s/rad. Arm at
# (0.3, 0): links 0.5/0.4 m, 2.0/1.0 kg. Rest-to-rest from (0, 0) to (pi/2, -pi/3) in 2 s,
# |tau| <= 5 N m, minimizing the residual vibration energy at T + 1e-3 integral |tau|^2.
# Intervals auto; the peers' grid: 50 uniform. Zero gravity.
name: p2_flexible_2r
model:
  urdf: ../../models/flexible_base_2r.urdf
  base: {type: flexible, dofs: [yaw], stiffness: 200.0, damping: 0.5}
  end_effector: {frame: tip, components: [x, y]}
task:
  duration: 2.0
  start: [0.0, 0.0]
  goal: [1.5707963267948966, -1.0471975511965976]
  rest: velocity
objective:
  residual_vibration: 1.0
  effort: 1.0e-3
limits: {torque: 5.0, velocity: none}    # as the reference problem: no joint velocity limit
transcription: {method: hermite-simpson, intervals: auto}
