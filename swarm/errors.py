"""The error a user's mistake raises: one line naming the field or file (exit code 2 at the CLI)."""


class ConfigError(ValueError):
    """A user mistake in a scenario, an override or an input; the message is one line naming the field."""
