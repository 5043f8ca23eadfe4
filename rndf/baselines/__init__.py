"""Baselines evaluated beside R-NDF."""
