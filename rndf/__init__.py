"""rndf: Relational Neural Descriptor Fields as a reproducible pipeline."""

__version__ = "0.1.0"

CATEGORIES = ("mug", "bowl", "bottle", "rack", "container")


def _register_config_resolvers() -> None:
    from rndf.config_resolvers import register

    register()


_register_config_resolvers()
