import numpy as np
import pytest
from hypothesis import given

from agents.vision.camera_geometry import projection_matrix
from agents.vision.trifocal2d import estimate_trifocal2d_linear, trifocal2d_from_cameras, trifocal2d_point_residuals
from vision_synth import PROPERTY, proportional_error, seeds, three_views


@PROPERTY
@given(seeds)
def test_tensor_from_cameras_satisfies_point_point_point(seed):
    K, Ts, X, uvs = three_views(seed, n=20)
    Ps = [projection_matrix(K, T) for T in Ts]
    T = trifocal2d_from_cameras(*Ps)
    res = trifocal2d_point_residuals(T, *uvs)
    scale = np.linalg.norm(T) * 640**3
    assert np.max(np.abs(res)) < 1e-10 * scale


@PROPERTY
@given(seeds)
def test_linear_estimate_recovers_tensor(seed):
    K, Ts, X, uvs = three_views(seed, n=12)
    T_true = trifocal2d_from_cameras(*[projection_matrix(K, T) for T in Ts])
    T = estimate_trifocal2d_linear(*uvs)
    assert proportional_error(T, T_true) < 1e-6


@pytest.mark.slow
def test_linear_estimate_graceful_with_noise():
    errs = []
    for seed in range(8):
        K, Ts, X, uvs = three_views(seed, n=60, noise=0.5)
        _, _, _, clean = three_views(seed, n=60)
        T = estimate_trifocal2d_linear(*uvs)
        # point transfer through the tensor: x3 from x1 and a line through x2
        # (the vertical line through x2), compared with the true x3
        h1 = np.c_[clean[0], np.ones(60)]
        l2 = np.c_[np.ones(60), np.zeros(60), -clean[1][:, 0]]
        x3 = np.einsum("ni,nj,ijk->nk", h1, l2, T)
        x3 = x3[:, :2] / x3[:, 2:]
        errs.append(np.median(np.linalg.norm(x3 - clean[2], axis=1)))
    assert np.median(errs) < 2.0


def test_degenerate():
    K, Ts, X, uvs = three_views(0, n=12)
    with pytest.raises(ValueError, match="too few"):
        estimate_trifocal2d_linear(uvs[0][:6], uvs[1][:6], uvs[2][:6])
    t = np.linspace(0, 1, 10)[:, None]
    line = np.hstack([t * 100, t * 50 + 3])
    with pytest.raises(ValueError, match="collinear"):
        estimate_trifocal2d_linear(line, uvs[1][:10], uvs[2][:10])
    P = projection_matrix(K, Ts[0])
    with pytest.raises(ValueError, match="coincident"):
        trifocal2d_from_cameras(P, P, projection_matrix(K, Ts[2]))
