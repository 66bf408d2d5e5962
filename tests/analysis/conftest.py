"""Shared builders of the analysis tests: hand-made contact arrangements with known forces."""
