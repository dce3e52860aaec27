"""Gait libraries at their documented path: solve.library, re-exported."""

from .solve.library import GaitLibrary, LibraryEntry, LibraryError  # noqa: F401
