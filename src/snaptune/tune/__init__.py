"""Tune stage: test-time optimisation of the snapped mesh (filled by the tune issue)."""
