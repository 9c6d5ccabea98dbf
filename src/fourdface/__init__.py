"""fourdface: 4D (3D video) face captures to clean meshes, tracked and registered
sequences, statistical models of expressions and interactions, and synthetic stimuli.

A reproduction of Vandeventer's thesis "4D (3D Dynamic) Statistical Models of
Conversational Expressions and the Synthesis of Highly-Realistic 4D Facial Expression
Sequences" (Cardiff University).
"""

from importlib.metadata import PackageNotFoundError, version

from fourdface.errors import CaptureFormatError, ConfigError, FourDFaceError

try:
    __version__ = version("fourdface")
except PackageNotFoundError:  # running from a source tree that was not installed
    __version__ = "0.0.0+unknown"

__all__ = ["CaptureFormatError", "ConfigError", "FourDFaceError", "__version__"]
