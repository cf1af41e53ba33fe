"""Evaluation sets in standard layouts and the peer comparison (issue 5)."""
