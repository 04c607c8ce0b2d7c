"""Logged experiments: input/output datasets and running them on the stage twin."""

from ddtp.experiments.dataset import Trajectory, TrajectorySet

__all__ = ["Trajectory", "TrajectorySet"]
