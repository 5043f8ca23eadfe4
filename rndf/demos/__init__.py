"""Demonstrations: one MCAP file per demo, written and read here."""

from rndf.demos.record import Demo, read_demo, read_demos, write_demo

__all__ = ["Demo", "read_demo", "read_demos", "write_demo"]
