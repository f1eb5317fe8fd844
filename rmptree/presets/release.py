"""The guided tree's obstacle distances, let go near its goal configuration: the map is
:class:`rmptree.maps.ReleasedDistances`, importable from here too."""

from ..maps.release import ReleasedDistances

__all__ = ["ReleasedDistances"]
