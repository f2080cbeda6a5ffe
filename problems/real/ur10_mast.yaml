# UR10 (example-robot-data) standing on the tip platform of a flexible mast under gravity: the
# mast bends (x, y), twists (yaw) and its tip tilts (pitch, roll), lightly damped, with modes
# near 2 Hz; its axial stiffness is high enough to leave z out. The mast starts at rest,
# sagged under the arm's weight, and the motion should leave it as still as possible.
name: ur10_mast
model:
  robot: ur10
  base:
    type: flexible
    dofs: [x, y, yaw, pitch, roll]
    stiffness: [2.0e4, 2.0e4, 1.5e3, 2.5e3, 2.5e3]   # N/m (x, y), N m/rad (yaw, pitch, roll)
    damping: [55.0, 55.0, 4.0, 6.0, 6.0]             # N s/m, N m s/rad: about 2% of critical
    body:
      mass: 60.0                                     # the tip platform, kg
      com: [0.0, 0.0, -0.05]
      inertia: [3.0, 3.0, 4.0]
      mount: {xyz: [0.0, 0.0, 0.05], rpy: [0.0, 0.0, 0.0]}   # the UR10 upright on it
  end_effector: tool0
  gravity: [0.0, 0.0, -9.81]
task:
  duration: 3.0
  start: [0.0, -1.8, 1.6, -1.4, -1.5708, 0.0]
  goal: [1.0, -1.3, 1.2, -1.5, -1.5708, 0.4]
  passive_start: equilibrium
objective:
  residual_vibration: 1.0
  effort: 1.0e-4
