"""The link's errors."""

from __future__ import annotations


class LinkError(RuntimeError):
    """The vehicle could not be reached, or the link was lost."""
