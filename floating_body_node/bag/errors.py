"""The one error class of :mod:`floating_body_node.bag`."""

from floating_body_node.core.errors import FloatingBodyError

__all__ = ["BagError"]


class BagError(FloatingBodyError):
    """A bag cannot be written or read; the message says what to fix."""
