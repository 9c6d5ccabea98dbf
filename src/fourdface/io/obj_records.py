"""OBJ and MTL text as statements: decoding, continued lines, records sorted by kind.

The first layer of :func:`fourdface.io.obj.read_obj`: a file's bytes become UTF-8 text with
``\n`` line ends (:func:`read_text`), and an OBJ text's statements are filed by record kind
with the line each starts on (:func:`split_records`), ignored statements dropped and unknown
ones refused. :func:`loadtxt` and :func:`to_float` turn numeric tokens into numbers.
"""

from __future__ import annotations

import re
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fourdface.errors import CaptureFormatError

_RECORDS = ("v", "vt", "vn", "f", "mtllib", "usemtl")
_IGNORED = frozenset(
    "o g s mg l p vp lod usemap maplib shadow_obj trace_obj bevel c_interp d_interp "
    "cstype deg bmat step curv curv2 surf parm trim hole scrv sp end con ctech stech".split()
)
_RUN_END = {key: re.compile(f"\n(?!{key} )") for key in ("v", "vt", "vn", "f")}
"""Where a run of lines starting with ``key `` ends (:func:`split_records`)."""


@dataclass
class Lines:
    """Record bodies (the text after the keyword) of one kind and their line numbers."""

    bodies: list[str] = field(default_factory=list)
    numbers: list[int] = field(default_factory=list)


def read_text(path: Path) -> str:
    """The text of an OBJ or MTL file, line ends normalised to ``\\n`` and tabs to spaces."""
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise CaptureFormatError(path, "file not found") from None
    except OSError as error:
        raise CaptureFormatError(path, f"file cannot be read ({error})") from None
    nul = data.find(b"\0")
    if nul >= 0:
        raise CaptureFormatError(
            path,
            "binary data (a NUL byte) where text was expected; not an OBJ/MTL text file",
            line=data.count(b"\n", 0, nul) + 1,
        )
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as error:
        raise CaptureFormatError(
            path,
            f"not UTF-8 text (byte 0x{data[error.start]:02x}); binary or wrongly encoded file",
            line=data.count(b"\n", 0, error.start) + 1,
        ) from None
    return text.replace("\r\n", "\n").replace("\r", "\n").replace("\t", " ")


def ends_mid_line(text: str, line: int) -> bool:
    """Whether ``line`` is the last line of ``text`` and has no newline."""
    return bool(text) and not text.endswith("\n") and line == text.count("\n") + 1


def _statements(text: str) -> tuple[list[str], list[int]]:
    """The statements of an OBJ text and their first lines.

    A line ending in a backslash continues on the next (the backslash becomes a space);
    comment lines are not continued.
    """
    lines = text.split("\n")
    statements: list[str] = []
    numbers: list[int] = []
    pending: str | None = None
    for number, line in enumerate(lines, 1):
        if pending is None:
            first = number
            if line.lstrip().startswith("#"):
                statements.append(line)
                numbers.append(number)
                continue
        else:
            line = pending + line
        stripped = line.rstrip()
        if stripped.endswith("\\"):
            pending = stripped[:-1] + " "
            continue
        pending = None
        statements.append(line)
        numbers.append(first)
    if pending is not None:
        statements.append(pending)
        numbers.append(first)
    return statements, numbers


def split_records(text: str, path: Path) -> dict[str, Lines]:
    """Sort the statements of an OBJ text by record kind, with the line each starts on;
    ignored statements are dropped.

    Without continued lines, a run of consecutive lines that all start with the same
    ``v ``, ``vt ``, ``vn `` or ``f `` (as every record of a file
    :func:`~fourdface.io.obj.write_obj` wrote) is split off at once; each line's body is the
    one it would have alone.
    """
    records = {key: Lines() for key in _RECORDS}
    if "\\" in text:
        statements, numbers = _statements(text)
        for number, line in zip(numbers, statements, strict=True):
            _add_statement(records, line, number, path)
        return records
    start, number, size = 0, 1, len(text)
    while start <= size:
        end = text.find("\n", start)
        end = size if end < 0 else end
        space = text.find(" ", start, end)
        key = text[start:space] if space > start else ""
        run_end = _RUN_END.get(key)
        if run_end is None:
            _add_statement(records, text[start:end], number, path)
            start, number = end + 1, number + 1
            continue
        found = run_end.search(text, end)
        stop = size if found is None else found.start()
        bodies = text[space + 1 : stop].split(f"\n{key} ")
        records[key].bodies.extend(bodies)
        records[key].numbers.extend(range(number, number + len(bodies)))
        start, number = stop + 1, number + len(bodies)
    return records


def _add_statement(records: dict[str, Lines], line: str, number: int, path: Path) -> None:
    """File one statement (line ``number``) under its record kind, or drop an ignored one."""
    key, _, body = line.partition(" ")
    lines = records.get(key)
    if lines is None:
        key, _, body = line.strip().partition(" ")
        if not key or key.startswith("#") or key in _IGNORED:
            return
        lines = records.get(key)
        if lines is None:
            raise CaptureFormatError(path, f"unknown OBJ statement {key!r}", line=number)
    lines.bodies.append(body)
    lines.numbers.append(number)


def loadtxt(lines: list[str], dtype: type, comments: str | None) -> np.ndarray | None:
    """NumPy's C parser on whitespace-separated ``lines`` (2-D; blank lines skipped).

    Returns None where it fails, for the caller's line-by-line path to explain.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "input contained no data": the caller checks rows
        try:
            return np.loadtxt(lines, dtype=dtype, ndmin=2, comments=comments)
        except ValueError:
            return None


def to_float(token: str, where: str, path: Path, number: int) -> float:
    """``token`` as a float (ASCII decimal syntax, as NumPy's parser accepts)."""
    if token.isascii() and "_" not in token:
        try:
            return float(token)
        except ValueError:
            pass
    raise CaptureFormatError(path, f"non-numeric token {token!r} in {where}", line=number)
