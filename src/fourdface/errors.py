"""The library's error types.

Every problem with an input file raises :class:`CaptureFormatError`, whose message names
the file, the line or element where known, and what was expected, so that a workflow log
says exactly which frame of which sequence is broken and why.
"""

from __future__ import annotations

from pathlib import Path


class FourDFaceError(Exception):
    """Base class of every error the library raises on purpose."""


class CaptureFormatError(FourDFaceError, ValueError):
    """A capture, annotation or landmark file is malformed, incomplete or inconsistent.

    Parameters
    ----------
    path
        The offending file (or ``None`` for in-memory data).
    problem
        What is wrong and what was expected, as one sentence.
    line
        1-based line number in ``path`` where the problem was found, if known.
    element
        Another locator where a line number does not apply (a tier name, a landmark name,
        a column), if known.
    """

    def __init__(
        self,
        path: str | Path | None,
        problem: str,
        *,
        line: int | None = None,
        element: str | None = None,
    ) -> None:
        self.path = Path(path) if path is not None else None
        self.problem = problem
        self.line = line
        self.element = element
        where = str(self.path) if self.path is not None else "<in-memory data>"
        if line is not None:
            where += f":{line}"
        if element is not None:
            where += f" [{element}]"
        super().__init__(f"{where}: {problem}")


class MissingTextureError(CaptureFormatError):
    """A frame's texture cannot be had: its MTL file, its material or its image is missing
    or unusable. The geometry may still be read (``read_obj(path, materials=False)``)."""


class ConfigError(FourDFaceError, ValueError):
    """A configuration key or value is invalid; the message names the key."""
