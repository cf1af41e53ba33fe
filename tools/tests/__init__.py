"""Tests of the Python tools (pytest; skipped when torch is missing)."""
