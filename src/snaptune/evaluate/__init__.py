"""Evaluation stage: mesh quality and accuracy against labels (CD, HD, thickness error)."""

from .accuracy import surface_distances, thickness_error
from .quality import cell_quality, format_report, quality_report

__all__ = ["cell_quality", "format_report", "quality_report", "surface_distances", "thickness_error"]
