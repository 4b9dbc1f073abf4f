"""Figures from trajectories (matplotlib, no display needed)."""

from .angle import plot_deformation, plot_inclination
from .shapes import plot_snapshots

__all__ = ["plot_deformation", "plot_inclination", "plot_snapshots"]
