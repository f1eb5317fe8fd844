"""The recorder's exception."""

from __future__ import annotations

from ..errors import RmpTreeError


class RecorderError(RmpTreeError):
    """A recorder was used after it was closed, or asked to draw what it cannot."""
