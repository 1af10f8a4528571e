"""eadrc.analysis.identify."""
