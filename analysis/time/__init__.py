"""eadrc.analysis.time."""
