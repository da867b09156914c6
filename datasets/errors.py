"""Errors that mean "the user's input is wrong": one clear line, no traceback wall."""


class DataError(ValueError):
    """Bad or missing input data. The message names the file/field and what to do."""


class ConfigError(ValueError):
    """A config value that cannot work. The message names the key and what to do."""
