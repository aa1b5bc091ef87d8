"""Errors that mean "the user asked for something wrong" (exit code 2, one line, no traceback)."""


class UserError(Exception):
    """Bad input: an unknown name, a misspelt key, a value out of range, a broken dataset.

    The message is printed as one line by the CLI, which then exits with code 2.
    """


class NonFiniteLossError(RuntimeError):
    """A training loss became NaN or Inf; the last good checkpoint is kept."""


class StorageError(RuntimeError):
    """A write failed for lack of room (disk full, quota, file-size limit); nothing half-written was kept.

    The CLI prints it as one line and exits with code 1; rerunning once there is room resumes.
    """
