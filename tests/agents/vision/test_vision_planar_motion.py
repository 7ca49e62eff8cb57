"""The planar-motion RANSAC vectorised over hypotheses (agents.vision.planar_motion) against a loop
over the same hypotheses written from its docstring, and its batched minimal fits against the
per-sample least-squares fits."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from agents.vision import planar_motion as pm
from agents.vision.fundamental import sampson_distance
from vision_synth import PROPERTY


def planar_matches(seed: int, n: int = 60, outliers: int = 15):
    """Centred pixels of points seen by two ground cameras (same height, rotation about y)."""
    rng = np.random.default_rng(seed)
    P = np.column_stack([rng.uniform(-4, 4, n), rng.uniform(-1.5, 1.0, n), rng.uniform(4, 12, n)])
    phi, t = rng.uniform(-0.4, 0.4), np.array([rng.uniform(-1, 1), 0.0, rng.uniform(-1, 1)])
    R = np.array([[np.cos(phi), 0, np.sin(phi)], [0, 1, 0], [-np.sin(phi), 0, np.cos(phi)]])
    Q = P @ R.T + t
    f = 300.0
    x1, x2 = f * P[:, :2] / P[:, 2:], f * Q[:, :2] / Q[:, 2:]
    bad = rng.choice(n, outliers, replace=False)
    x2[bad] += rng.uniform(-60, 60, (outliers, 2))
    return x1, x2, np.setdiff1d(np.arange(n), bad)


def loop_ransac(fit, err, x1, x2, samples, threshold):
    """One hypothesis at a time, as the docstring says: the first model with most inliers."""
    best, count = np.ones(len(x1), bool), -1
    for idx in samples:
        try:
            M = fit(x1[idx], x2[idx])
        except (ValueError, np.linalg.LinAlgError):
            continue
        inl = err(M, x1, x2) < threshold
        if inl.sum() > count:
            best, count = inl, int(inl.sum())
            if count == len(x1):
                break
    if best.sum() < 3:
        best = np.ones(len(x1), bool)
    return fit(x1[best], x2[best]), best


def test_draw_samples_are_distinct_sorted_and_uniform():
    S = pm.draw_samples(np.random.default_rng(0), 10, 3, 60000)
    assert S.shape == (60000, 3) and np.all(np.diff(S, axis=1) > 0) and S.min() >= 0 and S.max() < 10
    freq = np.bincount(S.ravel(), minlength=10) / S.size
    np.testing.assert_allclose(freq, 0.1, atol=0.004)
    triples = np.unique(S[:, 0] * 100 + S[:, 1] * 10 + S[:, 2], return_counts=True)[1]
    assert len(triples) == 120 and triples.min() > 0.6 * triples.mean()  # every 3-subset, alike


@PROPERTY
@given(st.integers(0, 2**31 - 1))
def test_batched_minimal_fits_are_the_least_squares_fits_of_each_sample(seed):
    x1, x2, _ = planar_matches(seed, outliers=0)
    idx = pm.draw_samples(np.random.default_rng(seed), len(x1), 3, 20)
    F, okF = pm.fit_planar_fundamental_many(x1[idx], x2[idx])
    H, okH = pm.fit_planar_homography_many(x1[idx], x2[idx])
    assert okF.all() and okH.all()
    for h in range(20):
        Fs = pm.fit_planar_fundamental(x1[idx[h]], x2[idx[h]])
        assert min(np.abs(F[h] - Fs).max(), np.abs(F[h] + Fs).max()) < 1e-9
        np.testing.assert_allclose(H[h], pm.fit_planar_homography(x1[idx[h]], x2[idx[h]]), rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(pm.planar_sampson_many(F[:3], x1, x2)[1], sampson_distance(F[1], x1, x2), atol=1e-9)
    np.testing.assert_allclose(pm.transfer_error_many(H[:3], x1, x2)[2], pm.transfer_error(H[2], x1, x2), rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("model", ["fundamental", "homography"])
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_vectorised_ransac_is_the_loop_over_the_same_hypotheses(model, seed):
    x1, x2, good = planar_matches(seed)
    many = {"fundamental": (pm.fit_planar_fundamental_many, pm.planar_sampson_many, pm.fit_planar_fundamental, sampson_distance),
            "homography": (pm.fit_planar_homography_many, pm.transfer_error_many, pm.fit_planar_homography, pm.transfer_error)}
    fit_many, err_many, fit, err = many[model]
    thr = 1.5 if model == "fundamental" else 200.0  # (off-plane points: the homography is loose)
    M, inl = pm.ransac(fit_many, err_many, fit, x1, x2, 3, thr, np.random.default_rng(seed), iters=200)
    samples = pm.draw_samples(np.random.default_rng(seed), len(x1), 3, 200)
    M_ref, inl_ref = loop_ransac(fit, err, x1, x2, samples, thr)
    np.testing.assert_array_equal(inl, inl_ref)
    np.testing.assert_allclose(M, M_ref, rtol=1e-12, atol=1e-15)
    if model == "fundamental":  # (an outlier moved along its epipolar line stays consistent)
        assert inl[good].all() and np.delete(inl, good).sum() <= 5


def test_planar_fundamental_is_a_function_of_the_generator():
    x1, x2, good = planar_matches(4)
    a = pm.planar_fundamental(x1, x2, np.random.default_rng(9))
    b = pm.planar_fundamental(x1, x2, np.random.default_rng(9))
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    assert a[1][good].all()
