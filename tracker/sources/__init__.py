"""Frame sources behind one interface (see :class:`tracker.sources.base.Source`).

``open_source(spec)`` turns a spec string into a source: a bare path or ``recording:PATH``,
``video:PATH``, ``camera:N`` (or ``camera:/dev/videoN``), ``stereo:L,R``, ``sbs:N``,
``realsense``, ``synthetic:SCENARIO``. ``list_sources()`` lists what can be opened now.
Camera sources go through :mod:`tracker.sources.devices`, whose fake backend
(``BODYDESK_FAKE_DEVICES`` or :func:`~tracker.sources.devices.fake_devices`) stands in for
cameras in tests.
"""

from .base import Source, SourceInfo
from .spec import SPEC_FORMS, list_sources, open_source

__all__ = ["Source", "SourceInfo", "open_source", "list_sources", "SPEC_FORMS"]
