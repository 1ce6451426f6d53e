"""
The one error hierarchy of :mod:`floating_body_node`.

Every error the numerical core raises on bad input derives from
:class:`FloatingBodyError` (and from ``ValueError``), with a message that says
what was wrong and what to do about it.
"""

__all__ = ["FloatingBodyError", "CaseError", "DatabaseError", "RadiationFitError"]


class FloatingBodyError(ValueError):
    """Base class of every error raised by floating_body_node on bad input."""


class CaseError(FloatingBodyError):
    """A case file (hull, mass, payload, BEM settings) is missing a field or has a bad value."""


class DatabaseError(FloatingBodyError):
    """A hydrodynamic database file is missing, unreadable or inconsistent."""


class RadiationFitError(FloatingBodyError):
    """The radiation data cannot be fitted (bad shapes, frequencies or fit options)."""
