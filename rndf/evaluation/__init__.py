"""Evaluations of learned components (descriptor quality) and of whole tasks."""
