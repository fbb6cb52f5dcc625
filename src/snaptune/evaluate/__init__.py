"""Evaluation stage: mesh quality now; accuracy metrics against labels join it later."""

from .quality import cell_quality, format_report, quality_report

__all__ = ["cell_quality", "format_report", "quality_report"]
