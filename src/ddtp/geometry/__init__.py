"""Target geometries Xi(s): contours, the letters and airfoil test cases, training shapes."""

from ddtp.geometry.contour import Contour, DeviationNorms, deviation_norms, point_segment_distance
from ddtp.geometry.kinematics import KinematicProfile, time_optimal_profile

__all__ = [
    "Contour",
    "DeviationNorms",
    "KinematicProfile",
    "deviation_norms",
    "point_segment_distance",
    "time_optimal_profile",
]
