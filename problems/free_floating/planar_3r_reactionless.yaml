# Planar free-floating 3R with a goal the arm can reach without turning the satellite: the goal
# is where the attitude-only reactionless law (30), q' = (E - A^+ A) xi with the constant
# xi = (0.6, -0.4, 0.5) rad/s, takes the arm from q = 0 in 1.5 s (A: the attitude row of
# H_p^-1 H_pq; tests/ocp/test_pipeline.py recomputes it). The planned motion must end with the
# satellite's attitude unchanged, as replayed.
name: planar_3r_reactionless
model:
  urdf: ../../models/planar_3r_satellite.urdf
  base:
    type: free
    dofs: planar
  end_effector:
    frame: tip
    components: [x, y]
task:
  duration: 5.0
  start: [0.0, 0.0, 0.0]
  goal: [0.31908428, -0.84869948, 0.71395043]
  rest: acceleration
objective:
  base_attitude: 1.0e+6          # |yaw(T) - yaw(0)|^2, rad^2
  base_motion: {base_yaw: 1.0}   # and keep it still on the way
  effort: 1.0e-3
limits:
  torque: 10.0
transcription: {method: hermite-simpson, intervals: auto}
