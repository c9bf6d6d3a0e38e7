"""Benchmark: build the full motion database from scratch, and open it.

"From scratch" means an empty cache: the dataset-2 archive is extracted again and every BVH
file parsed. Opening is timed several times and reported as the median.
"""

from __future__ import annotations

import statistics
import tempfile
import time
from dataclasses import replace
from pathlib import Path

from motiondb import open_database
from motiondb.build import build_database
from motiondb.settings import DatabaseSettings
from motiondb.sources import SourceListing, list_sources, resolve_source


def _first(listing: SourceListing, clips: int | None) -> SourceListing:
    return listing if clips is None else replace(listing, clips=listing.clips[:clips])


def run(source: Path | None = None, opens: int = 7, clips: int | None = None) -> dict:
    """clips: build from the first N clips only (the quick mode); None: all."""
    settings = DatabaseSettings()
    root = resolve_source(source, settings)
    with tempfile.TemporaryDirectory(prefix="storymotion-bench-db-") as tmp:
        cache, out = Path(tmp) / "cache", Path(tmp) / "db"
        started = time.perf_counter()
        listing = _first(list_sources(root, cache), clips)
        result = build_database(listing, out)
        build_s = time.perf_counter() - started
        started = time.perf_counter()
        build_database(_first(list_sources(root, cache), clips), out)
        noop_s = time.perf_counter() - started
        open_times = []
        for _ in range(opens):
            started = time.perf_counter()
            db = open_database(out)
            open_times.append(time.perf_counter() - started)
        return {
            "clips": result.summary["clips"],
            "frames": result.summary["frames"],
            "build_from_scratch_s": round(build_s, 2),
            "rebuild_noop_s": round(noop_s, 3),
            "open_median_s": round(statistics.median(open_times), 4),
            "open_max_s": round(max(open_times), 4),
            "version": db.version,
            "clips_limit": clips,
        }
