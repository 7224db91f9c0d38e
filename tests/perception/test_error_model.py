"""The oracle backend's error model has the statistics its parameters say."""
import numpy as np
import pytest

from psag.perception.config import DepthErrorConfig
from psag.perception.error_model import ar1, corrupt_depth, jitter_mask


def test_ar1_has_the_configured_std_and_correlation():
    x = ar1(np.random.default_rng(0), 40000, 0.08, 4.0)
    assert x.std() == pytest.approx(0.08, rel=0.05)
    lag1 = np.corrcoef(x[:-1], x[1:])[0, 1]
    assert lag1 == pytest.approx(np.exp(-1 / 4.0), abs=0.02)


def test_scale_drift_alone_multiplies_each_frame_by_its_own_factor():
    cfg = DepthErrorConfig(scale_sigma=0.1, shift_sigma_m=0.0, distortion_sigma=0.0, noise_sigma=0.0, edge_blur_px=0.0)
    gt = np.random.default_rng(1).uniform(0.5, 2.0, (30, 12, 16)).astype(np.float32)
    out = corrupt_depth(gt, cfg, np.random.default_rng(2))
    ratio = out / gt
    per_frame = ratio.reshape(30, -1)
    assert np.allclose(per_frame, per_frame[:, :1], rtol=1e-5)       # one factor per frame
    expected = np.exp(ar1(np.random.default_rng(2), 30, 0.1, cfg.scale_corr_frames))
    # the same generator order: the drift is the AR(1) series the seed gives
    assert np.allclose(per_frame[:, 0], expected, rtol=1e-5)


def test_full_error_model_is_beyond_per_frame_scale_and_shift():
    """Blur, noise and the fine field remain after the best per-frame affine fit: the correction
    the depth stage uses (scale, shift, coarser field) cannot undo the errors exactly."""
    v, u = np.mgrid[0:48, 0:64]
    gt = np.broadcast_to((1.0 + 0.01 * v + 0.3 * ((u > 30) & (v > 20))).astype(np.float32), (5, 48, 64)).copy()
    out = corrupt_depth(gt, DepthErrorConfig(), np.random.default_rng(3))
    for t in range(5):
        A = np.stack([gt[t].ravel(), np.ones(gt[t].size)], 1)
        coef, *_ = np.linalg.lstsq(A, out[t].ravel(), rcond=None)
        resid = np.abs(A @ coef - out[t].ravel()) / gt[t].ravel()
        assert resid.mean() > 0.005


def test_mask_jitter_moves_only_the_boundary():
    mask = np.zeros((64, 64), bool)
    mask[16:48, 16:48] = True
    out = jitter_mask(mask, 1.5, np.random.default_rng(0))
    assert (out != mask).any()
    assert out[22:42, 22:42].all() and not out[:8].any() and not out[:, :8].any()
    assert np.array_equal(jitter_mask(mask, 0.0, np.random.default_rng(0)), mask)
