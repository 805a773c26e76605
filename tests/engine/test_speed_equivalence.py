"""The speed work's shortcuts give what the plain forms give (session 6, issue #3)."""

import numpy as np

from tracker.hands import geodesic_from
from tracker.particles import MotionModel, predict


def _predict_plain(particles, model, rng):
    # the seven rng.normal calls predict made before they became one draw
    p = particles.copy()
    n = p.shape[0]
    scale = np.sqrt(p[:, 2] * p[:, 3])
    p[:, 4] = model.damping * p[:, 4] + rng.normal(0.0, model.vel_noise, n) * scale
    p[:, 5] = model.damping * p[:, 5] + rng.normal(0.0, model.vel_noise, n) * scale
    p[:, 0] += p[:, 4] + rng.normal(0.0, model.pos_noise, n) * scale
    p[:, 1] += p[:, 5] + rng.normal(0.0, model.pos_noise, n) * scale
    ds = rng.normal(0.0, model.scale_noise, n)
    p[:, 2] *= np.exp(ds + rng.normal(0.0, model.scale_noise * 0.5, n))
    p[:, 3] *= np.exp(ds + rng.normal(0.0, model.scale_noise * 0.5, n))
    sc = p[:, 2:4]
    np.minimum(np.maximum(sc, model.min_scale, out=sc), model.max_scale, out=sc)
    return p


def test_predict_draws_the_plain_forms_numbers():
    model = MotionModel(pos_noise=8.0, vel_noise=3.0, scale_noise=0.03, damping=0.9,
                        min_scale=0.5, max_scale=2.0)
    g = np.random.default_rng(1)
    start = np.column_stack([g.uniform(0, 320, 120), g.uniform(0, 240, 120),
                             g.uniform(0.6, 1.8, (120, 2)), g.normal(0, 2, (120, 2))])
    a_rng, b_rng = np.random.default_rng(9), np.random.default_rng(9)
    a = b = start
    for _ in range(5):  # several frames: the generators stay in step
        a, b = predict(a, model, a_rng), _predict_plain(b, model, b_rng)
        assert np.array_equal(a, b)
    assert a_rng.random() == b_rng.random()


def test_geodesic_limit_keeps_the_near_distances():
    # an L-shaped arm of skin, 3 px thick: 60 px along, then 40 px up
    m = np.zeros((80, 90), bool)
    m[70:73, 10:70] = True
    m[30:73, 67:70] = True
    ys, xs = np.nonzero(m)
    pts = np.stack([xs, ys], axis=1)
    root = int(np.argmin(np.hypot(xs - 10, ys - 71)))
    full = geodesic_from(pts, root)
    lim = geodesic_from(pts, root, limit=40.0)
    assert full is not None and lim is not None
    near = full <= 40.0
    assert near.any() and (~near).any()
    assert np.array_equal(lim[near], full[near])
    assert np.isnan(lim[~near]).all()
    assert np.nanmax(full) > 60.0 and np.nanmax(lim) <= 40.0
