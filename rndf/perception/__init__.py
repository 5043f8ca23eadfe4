"""Perception for unsegmented scenes: table removal and clustering (`segment`), roles (`roles`)."""
