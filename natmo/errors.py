"""Typed errors of natmo.

Every error names what was wrong and where, so that a user sees
``configs/robot/hrp2.yaml: contacts.left_foot.frame: unknown frame 'l_soel'`` instead of a bare
``KeyError`` three calls deeper. All derive from :class:`NatmoError`.
"""

from __future__ import annotations

__all__ = [
    "NatmoError",
    "ConfigError",
    "ModelError",
    "FrameError",
    "ConfigurationError",
    "ContactError",
    "InfeasibleError",
    "ProjectionError",
    "LibraryError",
]


class NatmoError(Exception):
    """Base class of all natmo errors."""


class ConfigError(NatmoError, ValueError):
    """A configuration file or value is malformed or out of range."""


class ModelError(NatmoError):
    """A robot model file is missing, unreadable or inconsistent between engines."""


class FrameError(NatmoError, KeyError):
    """An unknown frame, joint, contact or group name."""

    def __str__(self) -> str:  # KeyError quotes its message; show it plainly.
        return str(self.args[0]) if self.args else ""


class ConfigurationError(NatmoError, ValueError):
    """A configuration vector (q, v, a, tau) of the wrong size or with non-finite entries."""


class ContactError(NatmoError, ValueError):
    """A contact or stance that is malformed (duplicate names, bad friction, ...)."""


class InfeasibleError(NatmoError):
    """A problem that has no solution (no contact force balances the robot, ...)."""


class ProjectionError(InfeasibleError):
    """Whole-body IK could not bring the contact frames onto their stance.

    Attributes:
        q: The last iterate (not a valid projection).
        error: The remaining contact error norm [m, rad].
    """

    def __init__(self, message: str, *, q=None, error: float = float("nan")):
        super().__init__(message)
        self.q = q
        self.error = error


class LibraryError(NatmoError):
    """A natmo file (primitive library, plan, results) is stale, corrupt or of another version."""
