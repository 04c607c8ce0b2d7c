"""Excitation: random and regular input trajectories for the identification experiments."""

from ddtp.excitation.generate import generate_excitation

__all__ = ["generate_excitation"]
