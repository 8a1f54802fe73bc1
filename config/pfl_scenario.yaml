# The power-and-force-limiting scenario (docs/speed-governor.md): posture_controller
# parameters on top of config/posture_controller.yaml (both nodes and `lwa4 experiment
# --params` read it; `lwa4 analyze --params` and `lwa4 demo --governor-scenario` use it too).
# A wide lap of the closed curve that swings the shoulder (tip up to ~0.24 m/s at a 10 s lap,
# joints within 0.8 of their speed limits) past a face standing beside it at
# (-0.45, -0.35, 0.73) m: with the governor off, v_c/v_max reaches 1.07 there. Offline:
#   lwa4 experiment --out out/pfl --params config/pfl_scenario.yaml --human -0.45 -0.35 0.73 \
#     --body-region face --governor iso_ts_15066 --path-duration 10 --duration 14 \
#     --objective none minimize_force minimize_effective_mass --objective-point contact
posture_controller:
  ros__parameters:
    speed_governor: iso_ts_15066      # the ISO/TS 15066 speed governor (core/governor.py)
    objective_point: contact          # the objectives act at the arm's closest point to the person
    human_body_region: face           # the /human/position point is a face ...
    human_radius: 0.08                # m; ... of this radius
    trajectory:
      type: closed_curve
      amplitudes: [0.04, 0.2, -0.02]  # m; mostly y: joint 1 swings the arm around the base
      duration: 10.0                  # s; one lap
