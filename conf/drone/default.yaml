# Chapter 4: the hall and its pile, the camera and the wall features, the flight twin, the LiDAR, the
# height grid + GP, the planners and their common budget.  Sizes for CI in conf/profile/smoke.yaml.
defaults:
  - _self_
  - scene: dem             # conf/drone/scene/<name>.yaml: what lies in the hall (dvc.yaml flies each of `scenes`)
scenes: [dem, sand]        # drone_report's scenes: the first is the thesis's simulation (Figs 4.1, 4.5-4.8), each
                           # further one its warehouse experiment (Figs 4.9-4.12); dvc.yaml runs the stages per scene
terrain:                   # source: the scene's (dem | file | cone | sand)
  scale: 1.0e-3            # dem: the thesis scaled its DEM by 1e-3 in all three directions
  vertical_scale: 1.0      # dem, file: heights times this besides (the DEM at 1e-3 is 0.84 m high; a stockpile, metres)
  file: null               # source: file -> .npy / .npz (array "heights") / .csv, metres above the floor
  file_spacing_m: 0.1
  cone: {radius_m: 10.0, repose_deg: 30.0, spacing_m: 0.1, margin_m: 4.0}   # spans 2 (radius + margin): the box below must fit
features:                  # two panels on the east wall, facing the drone at yaw 0 (Fig 4.1)
  wall_x_m: 31.5
  panels:
    - {y: [0.0, 10.0], z: [1.0, 9.0], ny: 6, nz: 5}
    - {y: [17.0, 32.0], z: [1.0, 9.0], ny: 8, nz: 5}
localisation:
  altitude_m: 7.0          # Fig 4.5: z = 7 m, zero yaw
  yaw_rad: 0.0
  lattice_m: 0.5           # q_pos and Sigma^chi are computed on this lattice
  tau: 12.0                # C_free: q_pos > tau (1/m), i.e. sqrt(tr Sigma_p) < 8.3 cm
  box: {x: [1.0, 28.0], y: [1.0, 31.0], z: [6.0, 8.0]}
  no_fly: [[0.0, 14.0, 27.0, 32.0]]   # [x0, x1, y0, y1]: a crane bay (the thesis's top region)
# camera, flight (and the features a pose fix needs), lidar, map, volume, survey: ddtp.drone's Camera, FlightSettings,
# Lidar, MapSettings, VolumeSettings (the calibrated estimator) and SurveySettings (the independent survey, Fig. 4.11), their defaults unless set here (`python stages/drone_flight.py --cfg job` prints all)
budget:
  steps: 50                # the thesis's figures show 20 and 50 steps
  snapshot_steps: [20, 50]
start_xy: [2.0, 2.0]
planners:
  square_wave: {rect: [2.0, 27.0, 2.0, 25.5], legs: 5}   # its length / steps is every planner's step R
  greedy: {headings: 16}
  receding_horizon: {headings: 16, horizon: 3, beam: 3}
  predictor: {positions: 8, beams: 48}
planner: square_wave       # the drone_flight stage's planner (dvc.yaml runs each)
seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]   # each planner flies once per seed; both estimators see the same flights
calibration:               # drone_calibration: sigma^V over random halls (a scene's seeds share one terrain)
  halls: 12                # random layouts in the sand scene's hall (piles: ddtp.drone.terrain.RandomPiles)
  seed: 0
  planners: [square_wave, greedy, receding_horizon]
