"""Errors a user can act on: each names the file and the key that is wrong."""


class ConfigError(ValueError):
    def __init__(self, path, key, message):
        self.path, self.key = str(path), key
        super().__init__(f"{path}: {key}: {message}")


class UnknownTask(FileNotFoundError, ValueError):
    """A task name with no config/tasks/<task>.yaml (both a missing file and a bad value)."""
