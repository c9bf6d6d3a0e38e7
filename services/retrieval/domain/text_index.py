"""The text stage: caption embeddings in a FAISS inner-product index, and a query cache.

Captions are encoded with the sentence encoder the scheduler shares (runtime.text_encoder:
all-MiniLM-L6-v2, offline). Embeddings are
L2-normalised, so the inner product FAISS returns is the cosine similarity. A clip's
similarity to a text is the best over its captions. Embedding one sentence costs about 10 ms
on this CPU, so query embeddings are kept in an LRU cache owned by the index object.

Importing sentence-transformers and loading the model takes seconds (10 s on a busy machine),
longer than the rest of a short generation: the model is loaded on first use (LazyTextModel),
and a query that is one of the database's captions (every text the rules scheduler writes is
one) is answered from the captions' query embeddings saved with the artifacts (each caption
encoded on its own, exactly as a query is), so most runs never load it.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from dataclasses import dataclass

import faiss
import numpy as np

from runtime.text_encoder import SentenceEncoder, encode_texts


def distinct_captions(clips) -> tuple[list[str], np.ndarray, np.ndarray]:  # noqa: ANN001
    """(sorted distinct captions, caption index per (clip, caption) pair, clip id per pair)."""
    captions = sorted({cap for clip in clips for cap in clip.captions})
    at = {cap: i for i, cap in enumerate(captions)}
    pair_caption = np.array([at[cap] for clip in clips for cap in clip.captions], dtype=np.int64)
    pair_clip = np.array([clip.id for clip in clips for _ in clip.captions], dtype=np.int64)
    return captions, pair_caption, pair_clip


@dataclass(frozen=True)
class TextMatches:
    """Clips ranked by similarity to one text (best first)."""

    text: str
    clip_ids: np.ndarray  # (K,) int64
    similarities: np.ndarray  # (K,) float32 cosine
    captions: list[str]  # (K,) the caption each clip matched with
    primary_similarities: np.ndarray  # (K,) float32 cosine of each clip's own (first, most specific) caption


class TextIndex:
    def __init__(
        self,
        model: SentenceEncoder,  # a SentenceTransformer or LazyTextModel
        captions: list[str],
        embeddings: np.ndarray,
        pair_caption: np.ndarray,
        pair_clip: np.ndarray,
        nclips: int,
        cache_size: int = 4096,
        caption_queries: np.ndarray | None = None,
    ) -> None:
        """caption_queries: (C, 384) each caption encoded alone (answers those queries without the model)."""
        if embeddings.shape[0] != len(captions):
            raise ValueError(f"{len(captions)} captions but {embeddings.shape[0]} embeddings")
        if caption_queries is not None and caption_queries.shape != embeddings.shape:
            raise ValueError(f"caption query embeddings {caption_queries.shape}, captions {embeddings.shape}")
        self._known = {c: i for i, c in enumerate(captions)} if caption_queries is not None else {}
        self._caption_queries = caption_queries
        self.model = model
        self.captions = captions
        self.pair_caption = pair_caption
        self.pair_clip = pair_clip
        self.nclips = nclips
        # each clip's first caption is its most specific one (motiondb.captions.captions_for):
        # "walk happily" for a happy walk, whose last caption "walk" it shares with every walk
        first_pair = np.unique(pair_clip, return_index=True)[1]
        self.primary_caption = np.zeros(nclips, dtype=np.int64)
        self.primary_caption[pair_clip[first_pair]] = pair_caption[first_pair]
        self.index = faiss.IndexFlatIP(embeddings.shape[1])
        self.index.add(np.ascontiguousarray(embeddings, dtype=np.float32))
        self._cache: OrderedDict[str, np.ndarray] = OrderedDict()
        self._cache_size = cache_size
        self._lock = threading.Lock()  # requests run in a thread pool

    def embed(self, text: str) -> np.ndarray:
        """(1, 384) unit vector, cached."""
        row = self._known.get(text)
        if row is not None:
            return np.ascontiguousarray(self._caption_queries[row: row + 1], dtype=np.float32)  # type: ignore[index]
        with self._lock:
            hit = self._cache.get(text)
            if hit is not None:
                self._cache.move_to_end(text)
                return hit
        emb = encode_texts(self.model, [text])
        with self._lock:
            self._cache[text] = emb
            if len(self._cache) > self._cache_size:
                self._cache.popitem(last=False)
        return emb

    def rank_clips(self, text: str, top_k: int, max_candidates: int, margin: float = 0.0) -> TextMatches:
        """Clips by similarity, best first: the top_k (every clip tied with the k-th kept, since
        captions repeat across many clips and a plain top-k would cut through a tie), but only
        those within `margin` of the best, at most max_candidates.

        The margin bounds the set from below: with few clips of an action (Bandai's single
        "kick" take) a top-200 alone would fill the candidates with unrelated walks, and the
        outlier removal would then reject the one clip that says what the text says."""
        sims, ids = self.index.search(self.embed(text), len(self.captions))
        caption_sim = np.full(len(self.captions), -2.0, dtype=np.float32)
        caption_sim[ids[0]] = sims[0]
        pair_sim = caption_sim[self.pair_caption]
        order = np.argsort(-pair_sim, kind="stable")
        clips_sorted, first = np.unique(self.pair_clip[order], return_index=True)
        best_pair = order[first]  # best caption pair of each clip
        clip_sim = pair_sim[best_pair]
        ranking = np.argsort(-clip_sim, kind="stable")
        k = min(top_k, len(ranking))
        cutoff = max(clip_sim[ranking[k - 1]] - 1e-5, clip_sim[ranking[0]] - margin)
        keep = ranking[clip_sim[ranking] >= cutoff][:max_candidates]
        return TextMatches(
            text=text,
            clip_ids=clips_sorted[keep],
            similarities=clip_sim[keep].astype(np.float32),
            captions=[self.captions[self.pair_caption[best_pair[i]]] for i in keep],
            primary_similarities=caption_sim[self.primary_caption[clips_sorted[keep]]].astype(np.float32),
        )
