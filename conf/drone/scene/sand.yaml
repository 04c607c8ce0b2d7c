# @package drone
# The thesis's warehouse experiment (Sec. 4.7): loose sand at its angle of repose (ddtp.drone.terrain.sand_piles),
# flown on the same budget as the simulation; its independent survey (drone.survey) stands in for the SfM one.
scene: sand
terrain:
  source: sand
  sand:
    piles:
      - {start: [5.0, 9.0], end: [19.0, 11.0], height_m: 4.0}                # a ridge from a moving conveyor
      - {start: [22.0, 21.0], end: [22.0, 21.0], height_m: 3.2, cap_m: 2.6}   # a cone a loader has taken from
      - {start: [9.0, 22.0], end: [11.0, 23.0], height_m: 2.5}
