"""The one descriptor matcher (agents.vision.features.match_descriptors) against a brute-force
oracle, and the modules that use it keep their own semantics (gate, ratio, ties, order)."""

import math

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agents.multi.association.matching import match_pair
from agents.multi.epipole_geometry import mutual_nearest
from agents.servo.matching import match_descriptors as planar_match
from agents.vision.features import (
    Features,
    descriptor_distances,
    detect_and_describe,
    match_descriptors,
    match_descriptors_many,
    match_features,
)
from vision_scenes import pair
from vision_synth import PROPERTY


def oracle(dist, m1, m2, *, mutual=True, ratio=None, ratio_floor=0.0, ratio_both=False, max_distance=math.inf):
    """Loops over every pair, written from the docstring of match_descriptors: dist(i, j) exact."""
    out = []
    for i in range(m1 if m2 else 0):
        row = [dist(i, j) for j in range(m2)]
        j = min(range(m2), key=lambda c: (row[c], c))  # nearest, lowest index on ties
        best = row[j]
        col = [dist(r, j) for r in range(m1)]
        ok = best <= max_distance
        if mutual:
            ok &= min(range(m1), key=lambda r: (col[r], r)) == i
        if ratio is not None:
            seconds = [sorted(row)[1] if m2 > 1 else math.inf]
            if ratio_both:
                seconds.append(sorted(col)[1] if m1 > 1 else math.inf)
            for sec in seconds:
                ok &= best < ratio * (max(sec, ratio_floor) if ratio_floor > 0 else sec)
        if ok:
            out.append((i, j, best))
    return out


MANY = settings(PROPERTY, max_examples=300)


def as_list(m):
    return [(int(i), int(j), float(d)) for i, j, d in zip(m.idx1, m.idx2, m.distance)]


small_sets = st.tuples(st.integers(0, 7), st.integers(0, 7), st.integers(1, 4), st.integers(0, 2**32 - 1))
options = st.fixed_dictionaries(
    {
        "mutual": st.booleans(),
        "ratio": st.sampled_from([None, 0.5, 0.8, 1.0]),
        "ratio_floor": st.sampled_from([0.0, 1e-12]),
        "ratio_both": st.booleans(),
        "max_distance": st.sampled_from([math.inf, 1.0, math.sqrt(2.0), 2.0]),
    }
)


@MANY
@given(small_sets, options)
def test_exact_l2_matches_the_brute_force_oracle_with_ties(sizes, opts):
    # descriptors of small integers: equal distances and duplicated rows are common
    m1, m2, dim, seed = sizes
    rng = np.random.default_rng(seed)
    a = rng.integers(0, 3, (m1, dim)).astype(np.float32)
    b = rng.integers(0, 3, (m2, dim)).astype(np.float32)

    def dist(i, j):  # integer squared distance, then one correctly rounded sqrt (as cdist)
        return math.sqrt(sum((int(x) - int(y)) ** 2 for x, y in zip(a[i], b[j])))

    m = match_descriptors(a, b, **opts)
    assert m.idx1.dtype == np.int64 and m.idx2.dtype == np.int64 and m.distance.dtype == np.float64
    assert as_list(m) == oracle(dist, m1, m2, **opts)
    assert np.all(np.diff(m.idx1) > 0)  # sorted by the query index


@MANY
@given(small_sets, options)
def test_opencv_hamming_matches_the_brute_force_oracle_with_ties(sizes, opts):
    m1, m2, dim, seed = sizes
    rng = np.random.default_rng(seed)
    a = rng.integers(0, 4, (m1, dim * 4), dtype=np.uint8)
    b = rng.integers(0, 4, (m2, dim * 4), dtype=np.uint8)

    def dist(i, j):
        return float(sum(bin(int(x) ^ int(y)).count("1") for x, y in zip(a[i], b[j])))

    m = match_descriptors(a, b, metric=cv2.NORM_HAMMING, **opts)
    assert as_list(m) == oracle(dist, m1, m2, **opts)


@PROPERTY
@given(st.integers(1, 30), st.integers(1, 30), st.integers(0, 2**32 - 1), st.sampled_from([None, 0.7, 0.9]))
def test_mutual_matching_is_symmetric_and_a_one_to_one_map(m1, m2, seed, ratio):
    rng = np.random.default_rng(seed)
    a = rng.standard_normal((m1, 8))
    b = rng.standard_normal((m2, 8))
    ab = match_descriptors(a, b, ratio=ratio, ratio_both=True)
    ba = match_descriptors(b, a, ratio=ratio, ratio_both=True)
    assert sorted(zip(ab.idx1.tolist(), ab.idx2.tolist())) == sorted(zip(ba.idx2.tolist(), ba.idx1.tolist()))
    assert len(set(ab.idx2.tolist())) == len(ab)
    np.testing.assert_array_equal(ab.distance, descriptor_distances(a, b)[ab.idx1, ab.idx2])


def test_gram_distances_agree_with_exact_and_the_matcher_has_one_metric():
    rng = np.random.default_rng(3)
    a = rng.standard_normal((60, 32))
    b = a[rng.permutation(60)] + 0.05 * rng.standard_normal((60, 32))
    np.testing.assert_allclose(descriptor_distances(a, b, "gram"), descriptor_distances(a, b), atol=1e-7)
    assert len(match_descriptors(a, b, ratio=0.8)) == 60
    with pytest.raises(ValueError, match="metric must be 'exact' or an OpenCV norm, got 'gram'"):
        match_descriptors(a, b, metric="gram")


def test_empty_sets_bad_shapes_and_bad_ratio():
    d = np.ones((3, 4))
    for a, b in [(d[:0], d), (d, d[:0]), (np.zeros(0), d)]:
        m = match_descriptors(a, b)
        assert len(m) == 0 and m.idx1.dtype == np.int64
    with pytest.raises(ValueError, match="same D"):
        match_descriptors(d, np.ones((3, 5)))
    with pytest.raises(ValueError, match="ratio"):
        match_descriptors(d, d, ratio=1.5)
    with pytest.raises(ValueError, match="metric must be"):
        match_descriptors(d, d, metric="cosine")


def _bf_reference(f1, f2, strategy, ratio):
    """match_features as it was written on cv2.BFMatcher (crossCheck / knnMatch) directly."""
    if strategy == "crosscheck":
        ms = cv2.BFMatcher(f1.norm, crossCheck=True).match(f1.descriptors, f2.descriptors)
    else:
        knn = cv2.BFMatcher(f1.norm).knnMatch(f1.descriptors, f2.descriptors, k=2)
        ms = [p[0] for p in knn if len(p) == 2 and p[0].distance < ratio * p[1].distance]
    i1 = np.array([m.queryIdx for m in ms], int)
    i2 = np.array([m.trainIdx for m in ms], int)
    d = np.array([m.distance for m in ms], float)
    o = np.argsort(d, kind="stable")
    return i1[o], i2[o], d[o]


@pytest.mark.parametrize("method", ["sift", "orb"])
@pytest.mark.parametrize("strategy", ["crosscheck", "ratio"])
def test_match_features_gives_opencv_bfmatcher_results_bit_for_bit(method, strategy):
    _, _, im1, im2 = pair()
    f1, f2 = detect_and_describe(im1, method, 800), detect_and_describe(im2, method, 800)
    m = match_features(f1, f2, strategy, ratio=0.75)
    ref = _bf_reference(f1, f2, strategy, 0.75)
    assert len(m) > 100
    for got, want in zip((m.idx1, m.idx2, m.distance), ref):
        np.testing.assert_array_equal(got, want)


def test_match_features_ties_of_binary_descriptors_as_opencv():
    rng = np.random.default_rng(0)
    for _ in range(50):
        a = rng.integers(0, 4, (int(rng.integers(2, 9)), 32), dtype=np.uint8)
        b = rng.integers(0, 4, (int(rng.integers(2, 9)), 32), dtype=np.uint8)
        f = [Features(np.zeros((len(x), 2)), x, cv2.NORM_HAMMING, np.zeros(len(x)), np.zeros(len(x)), "orb") for x in (a, b)]
        for strategy in ("crosscheck", "ratio"):
            m = match_features(*f, strategy, 0.8)
            for got, want in zip((m.idx1, m.idx2, m.distance), _bf_reference(*f, strategy, 0.8)):
                np.testing.assert_array_equal(got, want)


def test_callers_keep_their_gate_and_tie_semantics():
    a = np.array([[0.0, 0.0], [5.0, 0.0]])
    b = np.array([[1.5, 0.0], [5.0, 3.0]])
    # association: strict gate (dist < max_dist); epipole consensus: at most max_distance
    assert match_pair(a, b, max_dist=1.5)[0].tolist() == []
    assert match_pair(a, b, max_dist=1.5000001)[0].tolist() == [0]
    assert mutual_nearest(a, b, 1.5)[0].tolist() == [0]
    # servo helpers: an exact match passes the ratio test even when its descriptor is there twice
    d2 = np.array([[0.0, 0.0], [0.0, 0.0], [9.0, 9.0]])
    i1, i2 = planar_match(a[:1], d2)
    assert i1.tolist() == [0] and i2.tolist() == [0]
    assert len(match_descriptors(a[:1], d2, ratio=0.8)) == 0  # Lowe's strict test: ambiguous
    # association: the ratio test along the column as well
    lo = np.array([[0.0], [0.9]])
    hi = np.array([[0.5]])
    assert match_pair(lo, hi, 10.0, 0.75)[0].tolist() == []  # 0.4 vs 0.5 in the column: ratio 0.8
    assert match_pair(lo, hi, 10.0, 0.85)[0].tolist() == [1]


def cdist_oracle(a, b, *, mutual=True, ratio=None, ratio_floor=0.0, ratio_both=False, max_distance=math.inf):
    """The float64 brute force on scipy's cdist (the matcher's former implementation), as the
    docstring defines the tests; ties to the lowest index."""
    from scipy.spatial.distance import cdist

    C = cdist(np.asarray(a, np.float64), np.asarray(b, np.float64))
    return oracle(lambda i, j: C[i, j], len(a), len(b), mutual=mutual, ratio=ratio, ratio_floor=ratio_floor,
                  ratio_both=ratio_both, max_distance=max_distance)


near_ties = st.tuples(st.integers(1, 40), st.integers(1, 40), st.sampled_from([2, 32, 128]),
                      st.sampled_from([1e-300, 1e-6, 1.0, 1e3, 1e100]), st.sampled_from([0.0, 1e-15, 1e-9, 1e-6]),
                      st.integers(0, 2**32 - 1))


@MANY
@given(near_ties, options)
def test_exact_l2_on_floats_with_near_ties_is_the_float64_brute_force(case, opts):
    """Random float descriptors at any scale, the second set made of copies of the first moved by
    ``jitter`` (near-ties well below float32's resolution, exact duplicates, a common offset):
    the float32 product only proposes candidates, the exact re-check decides, bit for bit."""
    m1, m2, dim, scale, jitter, seed = case
    rng = np.random.default_rng(seed)
    a = rng.standard_normal((m1, dim)) * scale + 3.0 * scale
    b = a[rng.integers(0, m1, m2)] * (1.0 + jitter * rng.standard_normal((m2, 1)))
    b[rng.random(m2) < 0.3] = rng.standard_normal(dim) * scale  # some unrelated rows
    if m2 > 1:
        b[-1] = b[0]  # a duplicated row: a tie of any two distances to it
    opts = dict(opts, max_distance=opts["max_distance"] * scale)
    assert as_list(match_descriptors(a, b, **opts)) == cdist_oracle(a, b, **opts)
    if 1e-30 < scale < 1e30:  # within float32's range
        a32, b32 = a.astype(np.float32), b.astype(np.float32)
        assert as_list(match_descriptors(a32, b32, **opts)) == cdist_oracle(a32, b32, **opts)


@PROPERTY
@given(st.integers(1, 30), st.lists(st.integers(0, 30), min_size=1, max_size=6), st.integers(0, 2**32 - 1), options)
def test_matching_against_many_sets_at_once_is_one_call_per_set(m1, sizes, seed, opts):
    rng = np.random.default_rng(seed)
    a = rng.integers(0, 3, (m1, 4)).astype(np.float32)
    sets = [rng.integers(0, 3, (n, 4)).astype(np.float32) for n in sizes]
    for got, d in zip(match_descriptors_many(a, sets, **opts), sets):
        want = match_descriptors(a, d, **opts)
        assert as_list(got) == as_list(want)


def test_matcher_rejects_non_finite_descriptors_and_keeps_no_state():
    a = np.ones((3, 4))
    with pytest.raises(ValueError, match="finite"):
        match_descriptors(a, np.full((2, 4), np.nan))
    rng = np.random.default_rng(0)
    x, y = rng.standard_normal((50, 8)), rng.standard_normal((70, 8))
    first = as_list(match_descriptors(x, y))
    match_descriptors(rng.standard_normal((300, 8)), rng.standard_normal((400, 8)))  # a larger call in between
    assert as_list(match_descriptors(x, y)) == first
