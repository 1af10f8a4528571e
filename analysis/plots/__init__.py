"""eadrc.analysis.plots."""
