"""Errors of the bag package: one hierarchy under ``BagError``."""

from __future__ import annotations

class BagError(Exception):
    """Base of every error raised by this module."""


class MessageDefinitionError(BagError):
    """No ``.msg`` definition was found for a type (or one of its fields)."""


class IncompleteBagError(BagError):
    """The bag was not closed (no ``metadata.yaml``, or a truncated ``.mcap``): recover it."""
