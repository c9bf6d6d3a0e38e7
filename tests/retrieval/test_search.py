"""FAISS search restricted to candidate clips equals the brute-force numpy scan; outliers."""

from __future__ import annotations

import gc

import numpy as np

from services.retrieval.domain.matcher import remove_outliers
from services.retrieval.domain.search import FeatureIndex, bruteforce_search


def _data(seed: int = 0, nclips: int = 30, per_clip: int = 50, d: int = 12):
    rng = np.random.default_rng(seed)
    frame_clip = np.repeat(np.arange(nclips), per_clip).astype(np.int32)
    x = rng.normal(size=(len(frame_clip), d)).astype(np.float32)
    allowed = rng.random(len(frame_clip)) < 0.7
    return rng, frame_clip, x, allowed


def test_restricted_faiss_search_matches_bruteforce() -> None:
    rng, frame_clip, x, allowed = _data()
    weights = rng.uniform(0.1, 3.0, size=x.shape[1]).astype(np.float32)
    frames = np.flatnonzero(allowed)
    index = FeatureIndex(x[frames] * np.sqrt(weights), frames, frame_clip, 30)
    gc.collect()  # the ids FAISS copied must not depend on temporaries staying alive
    for _ in range(20):
        q = rng.normal(size=x.shape[1]).astype(np.float32)
        clips = rng.choice(30, size=5, replace=False)
        costs, found = index.search(q * np.sqrt(weights), clips, 10)
        mask = allowed & np.isin(frame_clip, clips)
        bcosts, bfound = bruteforce_search(x, weights, q, mask, 10)
        assert np.all(np.isin(frame_clip[found], clips))
        assert np.all(allowed[found])
        np.testing.assert_allclose(costs, bcosts, rtol=1e-4, atol=1e-5)
        assert found[0] == bfound[0]


def test_search_never_returns_frames_outside_the_index() -> None:
    rng, frame_clip, x, allowed = _data(1)
    frames = np.flatnonzero(allowed)
    index = FeatureIndex(x[frames], frames, frame_clip, 30)
    costs, found = index.search(x[0], np.array([3]), 200)  # more than clip 3 holds
    assert len(found) == allowed[frame_clip == 3].sum()
    assert set(found.tolist()) <= set(frames.tolist())
    assert np.all(np.diff(costs) >= -1e-6)


def test_outlier_far_from_the_candidates_is_removed() -> None:
    rng = np.random.default_rng(0)
    desc = rng.normal(size=(40, 8))
    desc[7] += 25.0
    keep = remove_outliers(desc, mad_threshold=3.5, min_candidates=8)
    assert not keep[7]
    assert keep.sum() >= 36


def test_few_candidates_are_all_kept() -> None:
    desc = np.array([[0.0, 0.0], [0.1, 0.0], [50.0, 50.0]])
    assert remove_outliers(desc, mad_threshold=3.5, min_candidates=8).all()
