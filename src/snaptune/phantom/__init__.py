"""Phantom stage: synthetic CTA cases with ground truth (filled by the phantom issue)."""
