"""User-facing errors: each names the thing that is wrong and what to do about it."""


class RndfError(Exception):
    """An error caused by input or configuration, reported to the user as one line."""


class MeshError(RndfError):
    """A mesh that cannot be used (empty, degenerate, unreadable)."""


class ConfigError(RndfError):
    """A configuration value that cannot be honoured (unknown category, bad path)."""
