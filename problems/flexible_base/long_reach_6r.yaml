# Long-reach manipulator: a UR5-like 6R arm on the tip of a flexible boom, modelled as a 6-DOF
# visco-elastic base under gravity. Soft, lightly damped boom: with the arm locked, its modes
# (springs and gravity, about the sagged equilibrium) lie between 0.99 and 2.77 Hz at the start
# and between 0.97 and 2.72 Hz at the goal, damped 1.56 to 3.36% of critical at the start
# (tests/model/test_system.py computes them). The boom starts sagged under the arm's weight
# (passive_start: equilibrium) and the motion should leave it as still as possible.
name: long_reach_6r
model:
  urdf: ../../models/long_reach_6r.urdf
  base:
    type: flexible
    dofs: spatial
    stiffness: [6.0e3, 6.0e3, 8.0e3, 600.0, 600.0, 400.0]   # N/m (x, y, z), N m/rad (yaw, pitch, roll)
    damping: [26.0, 26.0, 30.0, 2.2, 2.2, 1.8]              # N s/m, N m s/rad
  end_effector: tool0
  gravity: [0.0, 0.0, -9.81]
task:
  duration: 3.0
  start: [0.0, -1.2, 1.5, -1.9, -1.5708, 0.0]
  goal: [0.8, -1.0, 1.2, -1.8, -1.5708, 0.3]
  passive_start: equilibrium    # the boom sags under the arm's weight before the motion
objective:
  residual_vibration: 1.0
  effort: 1.0e-4
transcription: {method: hermite-simpson, intervals: auto}   # refined where the 2.8 Hz mode needs it
