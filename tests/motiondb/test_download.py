"""The documented download path, against a local HTTP server that serves a repository archive."""

from __future__ import annotations

import http.server
import io
import threading
import zipfile
from pathlib import Path

import pytest

from motiondb.build import build_database
from motiondb.settings import DatabaseSettings
from motiondb.sources import SourceError, download_dataset, list_sources, resolve_source


def repository_zip(mocap: Path) -> bytes:
    """The layout of the public repository's zip: <repo>-main/dataset/<dataset>/{cfg,data}."""
    buf = io.BytesIO()
    base = "Bandai-Namco-Research-Motiondataset-main/dataset/Bandai-Namco-Research-Motiondataset-1"
    with zipfile.ZipFile(buf, "w") as zf:
        for name in ("content_label.txt", "style_label.txt"):
            zf.write(mocap / "bandai-1" / "cfg" / name, f"{base}/cfg/{name}")
        for stem in ("dataset-1_walk_normal_001", "dataset-1_bow_sad_001"):
            for suffix in (".bvh", ".json"):
                zf.write(mocap / "bandai-1" / "data" / f"{stem}{suffix}", f"{base}/data/{stem}{suffix}")
    return buf.getvalue()


@pytest.fixture
def archive_server(mocap_dir):
    payload = repository_zip(mocap_dir)
    requests: list[str] = []

    class Handler(http.server.BaseHTTPRequestHandler):
        def do_GET(self):  # http.server's name
            requests.append(self.path)
            if self.path != "/owner/repo/archive/refs/heads/main.zip":
                self.send_error(404)
                return
            self.send_response(200)
            self.send_header("Content-Length", str(len(payload)))
            self.end_headers()
            self.wfile.write(payload)

        def log_message(self, *args):
            pass

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{server.server_address[1]}/owner/repo", requests
    server.shutdown()


def test_download_then_build(archive_server, tmp_path):
    url, requests = archive_server
    settings = DatabaseSettings(cache_dir=tmp_path / "cache", dataset_repository=url)
    root = download_dataset(settings)
    assert requests == ["/owner/repo/archive/refs/heads/main.zip"]
    listing = list_sources(root, settings.cache_dir)
    assert {c.dataset for c in listing.clips} == {"bandai-1"}
    assert sorted(Path(c.name).name for c in listing.clips) == [
        "dataset-1_bow_sad_001.bvh",
        "dataset-1_walk_normal_001.bvh",
    ]
    assert build_database(listing, tmp_path / "db").summary["clips"] == 2
    download_dataset(settings)  # cached: no second request
    assert len(requests) == 1


def test_failed_download_says_what_to_do(archive_server, tmp_path):
    url, _ = archive_server
    settings = DatabaseSettings(cache_dir=tmp_path / "cache", dataset_repository=url + "-missing")
    with pytest.raises(SourceError, match="STORYMOTION_MOCAP"):
        download_dataset(settings)


def test_explicit_missing_source_is_an_error(tmp_path):
    with pytest.raises(SourceError, match="does not exist"):
        resolve_source(tmp_path / "nope", DatabaseSettings(cache_dir=tmp_path))
