"""The landmarking tool's errors: a request it cannot serve, and one it refuses."""

from __future__ import annotations

from fourdface.errors import FourDFaceError


class AnnotateError(FourDFaceError):
    """A request the tool cannot serve (unknown sequence or frame, incomplete landmarks)."""


class RefusedError(AnnotateError):
    """A request refused for the server's safety (answered 403, nothing read or written)."""
