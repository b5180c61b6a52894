"""The ``eigenmotion`` command line: parse, call the library, write. No math here."""

from .main import main

__all__ = ["main"]
