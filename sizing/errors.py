"""Errors the tool reports to a user as one line (file, key, value) with exit code 2."""

from __future__ import annotations


class InputError(ValueError):
    """Bad user input: a file, a key and the offending value.

    The CLI prints ``str(err)`` on one line and exits with code 2.
    """

    def __init__(self, message: str, *, file: str | None = None, key: str | None = None,
                 value: object = None, line: int | None = None):
        self.file, self.key, self.value, self.line = file, key, value, line
        where = []
        if file is not None:
            where.append(f"{file}" + (f":{line}" if line is not None else ""))
        if key is not None:
            where.append(f"key '{key}'")
        if value is not None:
            where.append(f"value {value!r}")
        prefix = ", ".join(where)
        super().__init__(f"{prefix}: {message}" if prefix else message)
