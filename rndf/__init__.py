"""rndf: Relational Neural Descriptor Fields as a reproducible pipeline."""

__version__ = "0.1.0"

CATEGORIES = ("mug", "bowl", "bottle", "rack", "container")
