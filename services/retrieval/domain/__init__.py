"""Retrieval domain: text-based motion matching over FAISS (paper Sec. 3.2).

The API other parts call in-process:
    matcher = load_matcher(db, settings)                 # loads (or builds once) every index
    for pick in matcher.match_plan(plan, seed=0, start=None): ...   # proto.v1.retrieval.Pick
    matcher.vocabulary()                                 # distinct captions
Heavy objects (text model, FAISS indexes, features) live in the matcher; no module globals.
"""

from __future__ import annotations

import logging
import time

from runtime.text_encoder import LazyTextModel, load_text_model
from services.retrieval.domain.artifacts import ArtifactError, FeatureStore, load_artifacts
from services.retrieval.domain.config import RetrievalConfig, load_config
from services.retrieval.domain.matcher import MotionMatcher, is_continuation
from services.retrieval.domain.plan_track import PlanError
from services.retrieval.domain.text_index import TextIndex, distinct_captions

log = logging.getLogger("storymotion.retrieval")


def load_matcher(db, settings) -> MotionMatcher:  # noqa: ANN001 - MotionDatabase, RetrievalSettings
    """The matcher for this database: text model, caption index, features, FAISS indexes."""
    import faiss

    t0 = time.perf_counter()
    # FAISS threads only: one query over ~20k candidate frames gains nothing from OpenMP on
    # shared cores. torch's thread count is left alone (the blender may share this process).
    faiss.omp_set_num_threads(settings.retrieval_threads)
    config = load_config(settings.retrieval_config)
    model = LazyTextModel(load_text_model)  # loaded only for a text that is no caption
    store = load_artifacts(
        db,
        settings.artifacts_dir(),
        model,
        build_if_missing=settings.retrieval_build_if_missing,
        epochs=settings.retrieval_ae_epochs,
    )
    captions, pair_caption, pair_clip = distinct_captions(db.clips)
    if captions != store.captions:
        raise ArtifactError("caption table of the artifacts differs from the database; rebuild them")
    text_index = TextIndex(
        model, captions, store.caption_embeddings, pair_caption, pair_clip, db.nclips,
        cache_size=config.text.cache_size, caption_queries=store.caption_queries,
    )
    matcher = MotionMatcher(
        db,
        store,
        text_index,
        config,
        max_text_chars=settings.retrieval_max_text_chars,
        max_plan_s=settings.retrieval_max_plan_s,
    )
    log.info(
        "retrieval ready in %.1f s (%d frames indexed)",
        time.perf_counter() - t0,
        matcher.indexes["locomotion"].nvectors,
    )
    return matcher


__all__ = [
    "ArtifactError",
    "FeatureStore",
    "MotionMatcher",
    "PlanError",
    "RetrievalConfig",
    "is_continuation",
    "load_matcher",
]
