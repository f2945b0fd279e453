"""The one exception type for bad user input (parameters, plant names, CLI arguments)."""

__all__ = ["ConfigError"]


class ConfigError(ValueError):
    """Invalid configuration: the message names the file or field and what was expected.

    The CLI turns it into one line on stderr and exit code 2.
    """
