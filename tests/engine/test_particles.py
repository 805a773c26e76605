import numpy as np
import pytest

from tracker import particles as pf


def test_systematic_resample_is_unbiased(rng):
    w = rng.random(50) ** 3
    w /= w.sum()
    counts = np.zeros(50)
    trials = 2000
    for _ in range(trials):
        counts += np.bincount(pf.systematic_resample(w, rng), minlength=50)
    expected = w * 50 * trials
    # expected copies proportional to the weights
    np.testing.assert_allclose(counts, expected, atol=0.05 * trials + 1e-9, rtol=0.05)


def test_systematic_resample_low_variance(rng):
    w = rng.random(200)
    w /= w.sum()
    idx = pf.systematic_resample(w, rng)
    copies = np.bincount(idx, minlength=200)
    assert idx.shape == (200,) and idx.min() >= 0 and idx.max() < 200
    assert np.all(np.abs(copies - 200 * w) < 1.0 + 1e-9)  # systematic: within one copy


def test_systematic_resample_spike_and_degenerate(rng):
    w = np.zeros(10)
    w[7] = 1.0
    assert np.all(pf.systematic_resample(w, rng) == 7)
    assert list(pf.systematic_resample(np.zeros(5), rng)) == [0, 1, 2, 3, 4]
    assert list(pf.systematic_resample(np.full(4, np.nan), rng)) == [0, 1, 2, 3]


def test_predict_constant_velocity_without_noise(rng):
    m = pf.MotionModel(pos_noise=0, vel_noise=0, scale_noise=0, damping=1.0)
    p = np.zeros((5, pf.STATE_DIM))
    p[:, pf.SX] = p[:, pf.SY] = 1.0
    p[:, pf.VX] = 3.0
    p[:, pf.VY] = -2.0
    q = pf.predict(p, m, rng)
    np.testing.assert_allclose(q[:, pf.CX], 3.0)
    np.testing.assert_allclose(q[:, pf.CY], -2.0)
    assert p[0, pf.CX] == 0  # the input is not modified


def test_predict_noise_scales(rng):
    m = pf.MotionModel(pos_noise=2.0, vel_noise=0.0, scale_noise=0.0, damping=0.0)
    p = np.zeros((20000, pf.STATE_DIM))
    p[:, pf.SX] = p[:, pf.SY] = 1.0
    q = pf.predict(p, m, rng)
    assert abs(q[:, pf.CX].std() - 2.0) < 0.1


def test_estimate_and_ess():
    p = np.zeros((4, pf.STATE_DIM))
    p[:, 0] = [0, 10, 20, 30]
    w = np.array([0, 0, 1, 1.0])
    assert pf.estimate(p, w)[0] == pytest.approx(25.0)
    assert pf.effective_sample_size(np.ones(8)) == pytest.approx(8.0)
    assert pf.effective_sample_size(np.eye(8)[3]) == pytest.approx(1.0)


def test_motion_model_validates():
    with pytest.raises(ValueError):
        pf.MotionModel(damping=1.5)
    with pytest.raises(ValueError):
        pf.MotionModel(pos_noise=-1)
