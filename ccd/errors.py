"""The one error type of the CCD and the converters: it names the file, the record and the fix."""

from __future__ import annotations


class CCDError(ValueError):
    """Bad input or a broken contract.

    The message always reads ``<file>[, <record>]: <problem>[ -- fix: <fix>]`` so that a user can find
    the offending file and record without reading a traceback.
    """

    def __init__(self, path, problem: str, record: str | None = None, fix: str | None = None):
        self.path = str(path) if path is not None else None
        self.record = record
        self.problem = problem
        self.fix = fix
        where = self.path or "<input>"
        if record:
            where += f", {record}"
        msg = f"{where}: {problem}"
        if fix:
            msg += f" -- fix: {fix}"
        super().__init__(msg)
