"""Comparisons that reproduce the seeds' results sections with the whole pipeline."""
