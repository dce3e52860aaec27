"""Errors the command line turns into one-line messages and exit statuses."""

EXIT_INPUT, EXIT_SOLVER = 2, 3


class CliError(Exception):
    def __init__(self, message: str, status: int = EXIT_INPUT):
        super().__init__(message)
        self.status = status
