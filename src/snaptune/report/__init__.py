"""Report stage: figures and summaries of results (filled by later issues)."""
