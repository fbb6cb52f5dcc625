"""Snap stage: the network that deforms the template in one pass (filled by the snap issue)."""
