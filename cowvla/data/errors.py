"""The one error type for unreadable datasets and invalid data requests.

A `DatasetError` message is a single line that names the offending file or key and says what
was expected there, so a broken dataset can be fixed without reading the loader; being a
`UserError`, it ends a command with that line and exit code 2.
"""

from __future__ import annotations

from cowvla.errors import UserError


class DatasetError(UserError):
    """A dataset on disk, or a request made of one, does not have the expected form."""
