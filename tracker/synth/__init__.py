"""The synthetic studio: a person's upper body in a cluttered room, with exact ground truth.

``SyntheticSource(scenario, kind=...)`` renders frames behind the common
:class:`~tracker.sources.base.Source` interface (RGB-D, a raw stereo pair or a single colour
camera) and gives the ground truth of every frame; ``render_recording`` writes a recording
folder. See docs/synthetic-studio.md.
"""

from .scenarios import SCENARIOS
from .source import StudioOptions, SyntheticSource, render_recording

__all__ = ["SCENARIOS", "StudioOptions", "SyntheticSource", "render_recording"]
