# The planar space manipulator carrying a 5 kg payload 10 cm beyond its tip (a captured
# object): the same rest-to-rest motion as planar_3r, with the heavier hand disturbing the
# satellite more.
name: planar_3r_payload
model:
  urdf: ../../models/planar_3r_satellite.urdf
  base:
    type: free
    dofs: planar
  end_effector:
    frame: tip
    components: [x, y]
  payload: {mass: 5.0, com: [0.1, 0.0, 0.0], inertia: [0.02, 0.02, 0.02]}   # kg, m, kg m^2
task:
  duration: 5.0
  start: [0.0, 0.0, 0.0]
  goal: [1.0471975511965976, -0.7853981633974483, 0.5235987755982988]
objective:
  base_motion: {base_yaw: 1.0}
  effort: 1.0e-3
limits:
  torque: 10.0
transcription: {method: hermite-simpson, intervals: auto}
