# A sweep of the paper's 2R arm on its flexible base (planner sweep): how the optimum and its
# residual vibration move with the motion's duration, the first joint's goal and the base
# stiffness. 12 x 8 x 3 = 288 cases; duration and goal are parameters of one built problem,
# each stiffness is a model (a build per worker and stiffness). Each case starts from the plan
# of the previous case of its worker's chunk.
#   planner sweep problems/sweeps/flexible_2r_duration_goal.yaml --workers 2
# writes results/sweeps/flexible_2r_duration_goal/: rows.jsonl, sweep.parquet, sweep.md and
# figures.
case: ../flexible_base/flexible_2r.yaml   # relative to this file
vary:                                     # key paths as in --set; the last varies fastest
  model.base.stiffness: [100, 200, 400]   # a list is taken as is
  task.duration: {linspace: [0.8, 3.0, 12]}
  task.goal.0: {linspace: [0.2, 1.6, 8]}
mode: grid                                # or {random: 500, seed: 1}
warm_start: neighbour                     # or case (the case's own)
