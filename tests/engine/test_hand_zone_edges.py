"""The face zone's depth and skin templates when the face lies at or beyond the image's edge
(a person leaving the view): the skin mask is still made, nothing raises."""

import numpy as np
import pytest

from tracker.hands import HandFinder
from tracker.histogram import colour_index
from tracker.skin import SkinModel

from ._blobs import SHIRT, SKIN, background, draw_blob


@pytest.mark.parametrize("with_depth", [True, False])
@pytest.mark.parametrize("face", [(318.0, 38.0, 36.0, 44.0), (330.0, 40.0, 30.0, 40.0),
                                  (-40.0, 30.0, 30.0, 40.0), (150.0, 236.0, 30.0, 40.0)])
def test_a_face_zone_outside_the_image_gives_a_mask_and_no_error(rng, with_depth, face):
    img = background(rng)
    fg = np.zeros(img.shape[:2], bool)
    depth = np.full(img.shape[:2], 3.0)
    draw_blob(img, (160, 150), (60, 90), SHIRT, rng, fg, depth, 1.55)
    draw_blob(img, (160, 60), (18, 22), SKIN, rng, fg, depth, 1.5)
    draw_blob(img, (230, 150), (9, 9), SKIN, rng, fg, depth, 1.3)  # a hand
    skin = SkinModel.from_face(img, (142.0, 38.0, 36.0, 44.0))
    f = HandFinder()
    idx = colour_index(img, 5)
    for hands in ([(230.0, 150.0), (90.0, 150.0)], [(230.0, 150.0)], []):  # learn, then use
        m = f.skin_mask(skin.lut(5), idx, fg, face, depth=depth if with_depth else None,
                        head_depth=1.5 if with_depth else None, hands=hands)
        assert m.shape == img.shape[:2] and m.dtype == bool
        assert m[150, 230]  # the hand, far from the zone, is skin
