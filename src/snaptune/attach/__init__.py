"""Attach stage: calcium meshed onto the tissue with shared nodes, C-MAC (filled by its issue)."""
