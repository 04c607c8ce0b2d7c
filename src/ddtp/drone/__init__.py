"""Chapter 4: quadcopter volume estimation in a hall: terrain, localisation, flight twin, LiDAR, height-grid fusion, sparse GP, planners, missions."""

from ddtp.drone.localisation import (
    Camera,
    FlightBox,
    estimate_pose,
    feasible,
    pose_covariance,
    q_pos,
    q_pos_map,
    wall_features,
)
from ddtp.drone.terrain import Terrain, cone, from_dem, from_file

__all__ = [
    "Camera",
    "FlightBox",
    "Terrain",
    "cone",
    "estimate_pose",
    "feasible",
    "from_dem",
    "from_file",
    "pose_covariance",
    "q_pos",
    "q_pos_map",
    "wall_features",
]
