# The paper's 2R arm on a 1-DOF flexible base, with a goal ON the reactionless path: the
# reaction null space of a 2R arm on a 1-DOF base is one-dimensional, so reactionless motions
# follow one curve through joint space. The goal is where (30) with xi = (0.2, -1.0) rad/s takes
# the arm from q = 0 in 1.5 s (tests/test_compare.py recomputes it). Minimizing the moment the
# arm exerts about the base axis should reproduce that curve: compare with `planner compare`.
name: flexible_2r_reactionless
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
  goal: [0.26046072, -1.50538325]
objective:
  base_reaction: {force: 0.0, moment: 1.0}   # the moment about the base axis (and about x, y)
  effort: 1.0e-6                              # a whisper, to pick one timing of the curve
limits:
  torque: 5.0
warm_start: linear            # do not start IPOPT on the answer
