"""Frame sources behind one interface (see :class:`tracker.sources.base.Source`).

``open_source(spec)`` turns a spec string into a source: a bare path or ``recording:PATH``,
``video:PATH``, ``camera:N`` (or ``camera:/dev/videoN``), ``stereo:L,R``, ``sbs:N``,
``realsense``, ``synthetic:SCENARIO``.
"""

from .base import Source, SourceInfo

__all__ = ["Source", "SourceInfo"]
