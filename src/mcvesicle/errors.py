"""Errors that carry a one-line message meant for the user."""


class McvesicleError(Exception):
    """Base class of the package's own errors."""


class ConfigError(McvesicleError, ValueError):
    """Invalid configuration: names the field and what is allowed (CLI exit status 2)."""

    def __init__(self, field: str, message: str) -> None:
        self.field = field
        super().__init__(f"{field}: {message}" if field else message)


class DegenerateShapeError(McvesicleError, ValueError):
    """A shape for which the requested quantity is undefined (for example an exact circle)."""
