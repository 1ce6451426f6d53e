"""The one error class of :mod:`floating_body_node.bag`."""

from floating_body_node.core.errors import FloatingBodyError

__all__ = ["BagError", "StampError"]


class BagError(FloatingBodyError):
    """A bag cannot be written or read; the message says what to fix."""


class StampError(BagError):
    """A message decodes, but its header stamp is none a sensor sends (nanoseconds >= 1e9, negative seconds)."""
