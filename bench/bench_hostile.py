"""Hostile-input benchmark: does the gateway keep serving while it is attacked?

`storymotion bench hostile --json` starts a real `storymotion serve` (the embedded pipeline) with
API keys and its own redis-server (rate and stream limits, jobs; no job worker), then:

1. quiet: a normal generate from key "normal" (the park story, NDJSON to the done line), the
   median of `repeats` runs;
2. attacked: `per_kind` hostile requests of each kind below from key "hostile", `workers` at a
   time, while the same normal generate runs again from the other key (side by side: the
   ratio attacked / quiet is the figure, target <= 2);
3. after: the gateway process's CPU until it is idle again (under 10 % of a core over 0.5 s;
   target: within the request deadline, 20 s), and its resident memory against its value
   before the attack (target: within 10 %).

Every hostile answer is recorded by kind (status and error type, slowest answer). Each kind
attacks from its own key, with the default limits (20 requests/s, burst 60, 8 streams per key),
so each request reaches the code it attacks rather than only the rate limiter.
`--quick` (the test in tests/gateway/test_bench_hostile.py): 3 of each kind, one repeat, a
one-sentence story. Logs go to stderr; one JSON object to stdout.
"""

from __future__ import annotations

import base64
import json
import os
import shutil
import statistics
import struct
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from contextlib import ExitStack, contextmanager
from pathlib import Path

import httpx

from bench.processes import serving_process
from runtime.localnet import free_port

ROOT = Path(__file__).resolve().parents[1]
NORMAL_KEY = "bench_normal_key_bbbbbbbbbbbbbbbbbbbbbb"
KINDS = ("glb_self_child_rig", "glb_nan_translation", "bvh_rig_9000_joints", "nan_in_scene", "oversize_body",
         "batch_of_100_stories", "job_events_flood", "ws_oversize_message", "ws_binary_frame", "ws_never_speaks")


def hostile_key(kind: str) -> str:
    """Each kind attacks from its own key, so that each meets the limits as one client would
    (its own rate bucket and stream slots) rather than only the rate limiter."""
    return f"bench_hostile_{kind}_key_xxxxxxxxxxxx"
STORY = (ROOT / "examples" / "stories" / "park.txt").read_text().strip()
QUICK_STORY = "He walks to the fountain."
DEADLINE_S = 20.0  # GatewaySettings.stage_deadline_s
FIRST_MESSAGE_TIMEOUT_S = 2.0


def _log(msg: str) -> None:
    print(f"[bench hostile] {msg}", file=sys.stderr, flush=True)


# ------------------------------------------------------------------------------ hostile inputs

def _glb(nodes: list[dict]) -> str:
    """A GLB of just these nodes (JSON written by hand, as a client may), base64."""
    doc = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}], "nodes": nodes}
    text = json.dumps(doc).encode()
    text += b" " * ((-len(text)) % 4)
    data = b"glTF" + struct.pack("<II", 2, 12 + 8 + len(text)) + struct.pack("<I", len(text)) + b"JSON" + text
    return base64.b64encode(data).decode()


def _wide_bvh(njoints: int) -> str:
    kids = "".join(f"JOINT j{k}\n{{\nOFFSET 0 1 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n}}\n"
                   for k in range(njoints))
    values = " ".join(["0"] * (6 + 3 * njoints))
    return ("HIERARCHY\nROOT hips\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation "
            f"Yrotation\n{kids}}}\nMOTION\nFrames: 1\nFrame Time: 0.0333\n{values}\n")


def _generate(story: str, **extra: object) -> dict:
    return {"story": story, "scene_name": "park", "seed": 0, "blend_method": "inertialization", **extra}


class Hostile:
    """The hostile requests, each a callable (base url) -> (status or close code, error type)."""

    def __init__(self, url: str, story: str) -> None:
        self.url = url
        self.story = story
        self.self_child_glb = _glb([{"name": "root", "children": [1]}, {"name": "j1", "children": [1]}])
        self.nan_glb = _glb([{"name": "r", "translation": [0.0, float("nan"), 0.0], "children": [1]}, {"name": "a"}])
        self.wide_bvh = _wide_bvh(9000)  # under 1 MiB, 9,000 joints
        self.job_id: str | None = None
        # bodies made once: the client's own CPU shares this machine with the gateway
        self.bodies = {
            "glb_self_child_rig": json.dumps(_generate(story, format="bvh", rig={"glb_base64": self.self_child_glb})),
            "glb_nan_translation": json.dumps(_generate(story, format="bvh", rig={"glb_base64": self.nan_glb})),
            "bvh_rig_9000_joints": json.dumps(_generate(story, format="bvh", rig={"bvh": self.wide_bvh})),
            "nan_in_scene": self._nan_scene_body(),
            "oversize_body": '{"story": "' + "a" * 1_100_000 + '", "scene_name": "park"}',
            "batch_of_100_stories": json.dumps({"batch": [_generate(story)] * 100}),
            "ws_oversize_message": json.dumps(_generate("a" * 1_100_000)),
        }
        self._local = threading.local()

    def _client(self) -> httpx.Client:
        client = getattr(self._local, "client", None)
        if client is None:
            client = self._local.client = httpx.Client(timeout=60)
        return client

    def _nan_scene_body(self) -> str:
        scene = json.loads((ROOT / "examples" / "scenes" / "park.json").read_text())
        body = json.dumps(_generate(self.story, scene_name=None, scene=scene))
        return body.replace('"facing": 0}', '"facing": NaN}', 1)

    def kinds(self) -> dict[str, Callable[[], tuple[object, str]]]:
        fns = (self.glb_self_child, self.glb_nan, self.bvh_wide, self.nan_scene, self.oversize_body, self.batch,
               self.job_events, self.ws_oversize, self.ws_binary, self.ws_idle)
        return dict(zip(KINDS, fns, strict=True))

    @staticmethod
    def _auth(kind: str) -> dict[str, str]:
        return {"Authorization": f"Bearer {hostile_key(kind)}"}

    def _post(self, kind: str, path: str) -> tuple[object, str]:
        r = self._client().post(self.url + path, content=self.bodies[kind].encode(),
                                headers={**self._auth(kind), "Content-Type": "application/json"})
        return r.status_code, _error_type(r)

    def glb_self_child(self) -> tuple[object, str]:
        return self._post("glb_self_child_rig", "/v1/generate")

    def glb_nan(self) -> tuple[object, str]:
        return self._post("glb_nan_translation", "/v1/generate")

    def bvh_wide(self) -> tuple[object, str]:
        return self._post("bvh_rig_9000_joints", "/v1/generate")

    def nan_scene(self) -> tuple[object, str]:
        return self._post("nan_in_scene", "/v1/generate")

    def oversize_body(self) -> tuple[object, str]:
        return self._post("oversize_body", "/v1/generate")

    def batch(self) -> tuple[object, str]:
        return self._post("batch_of_100_stories", "/v1/jobs")

    def job_events(self) -> tuple[object, str]:
        """An SSE progress stream of a queued job (no worker runs it), held 1 s, then dropped."""
        if self.job_id is None:
            r = httpx.post(self.url + "/v1/jobs", json={"request": _generate(self.story)},
                           headers=self._auth("job_events_flood"), timeout=60)
            self.job_id = r.json()["jobs"][0]["id"] if r.status_code == 202 else "none"
        with httpx.Client(timeout=5) as c, c.stream("GET", f"{self.url}/v1/jobs/{self.job_id}/events",
                                                   headers=self._auth("job_events_flood")) as r:
            if r.status_code != 200:
                r.read()
                return r.status_code, _error_type(r)
            time.sleep(1.0)
            return 200, "held 1 s, dropped"

    def _ws(self, kind: str, send: Callable[[object], None]) -> tuple[object, str]:
        from websockets.exceptions import ConnectionClosed
        from websockets.sync.client import connect

        url = self.url.replace("http://", "ws://") + f"/v1/stream?api_key={hostile_key(kind)}"
        try:
            with connect(url, open_timeout=10, close_timeout=2, max_size=2**24) as ws:
                send(ws)
                try:
                    m = json.loads(ws.recv(timeout=FIRST_MESSAGE_TIMEOUT_S + 10))
                except ConnectionClosed as exc:
                    return f"close {exc.rcvd.code if exc.rcvd else 'none'}", ""
                if m.get("type") == "error":
                    return m["error"]["type"], m["error"]["type"]
                return m.get("type", "?"), ""
        except ConnectionClosed as exc:
            return f"close {exc.rcvd.code if exc.rcvd else 'none'}", ""

    def ws_oversize(self) -> tuple[object, str]:
        return self._ws("ws_oversize_message",
                        lambda ws: ws.send(self.bodies["ws_oversize_message"]))  # type: ignore[attr-defined]

    def ws_binary(self) -> tuple[object, str]:
        return self._ws("ws_binary_frame",
                        lambda ws: ws.send(json.dumps(_generate(self.story)).encode()))  # type: ignore[attr-defined]

    def ws_idle(self) -> tuple[object, str]:
        return self._ws("ws_never_speaks", lambda ws: None)


def _error_type(r: httpx.Response) -> str:
    try:
        return str(r.json()["error"]["type"])
    except (ValueError, KeyError, TypeError):
        return ""


# ------------------------------------------------------------------------------ processes

def _proc_cpu_s(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _proc_rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return 0.0


@contextmanager
def _redis() -> Iterator[str | None]:
    if shutil.which("redis-server") is None:
        _log("no redis-server: jobs and per-key limits are off for this run")
        yield None
        return
    port = free_port(6390)
    with tempfile.TemporaryDirectory() as d:
        proc = subprocess.Popen(["redis-server", "--port", str(port), "--bind", "127.0.0.1", "--dir", d,
                                 "--save", "", "--appendonly", "no"], stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL)
        try:
            time.sleep(0.3)
            yield f"redis://127.0.0.1:{port}/0"
        finally:
            proc.terminate()
            proc.wait(10)


@contextmanager
def _gateway(redis_url: str | None) -> Iterator[tuple[str, int]]:
    port = free_port()
    env = {**os.environ, "PYTHONPATH": str(ROOT), "STORYMOTION_GATEWAY_HOST": "127.0.0.1",
           "STORYMOTION_API_KEYS": ",".join([f"normal={NORMAL_KEY}", *(f"{k}={hostile_key(k)}" for k in KINDS)]),
           "STORYMOTION_FIRST_MESSAGE_TIMEOUT_S": str(FIRST_MESSAGE_TIMEOUT_S)}
    if redis_url:
        env["STORYMOTION_REDIS_URL"] = redis_url
    sm = str(Path(sys.executable).parent / "storymotion")
    log = Path(tempfile.gettempdir()) / f"bench-hostile-{os.getpid()}.log"
    url = f"http://127.0.0.1:{port}"
    with serving_process([sm, "serve", "--port", str(port)], env, url + "/readyz", log, ROOT, 300) as proc:
        yield url, proc.pid


def _normal(url: str, story: str) -> float:
    """Seconds for a normal generate from the other key, to its done line."""
    t0 = time.perf_counter()
    with httpx.stream("POST", url + "/v1/generate", json=_generate(story),
                      headers={"Authorization": f"Bearer {NORMAL_KEY}"}, timeout=300) as r:
        if r.status_code != 200:
            r.read()
            raise RuntimeError(f"the normal generate failed: {r.status_code} {r.text[:300]}")
        for line in r.iter_lines():
            if line.startswith('{"type":"done"'):
                break
            if line.startswith('{"type":"error"'):
                raise RuntimeError(line[:300])
    return time.perf_counter() - t0


def _wait_idle(pid: int, limit_s: float, busy: float = 0.10) -> float:
    """Seconds until the process uses under `busy` of a core over 0.5 s (limit_s + 1 if never)."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < limit_s:
        c0, w0 = _proc_cpu_s(pid), time.monotonic()
        time.sleep(0.5)
        if (_proc_cpu_s(pid) - c0) / (time.monotonic() - w0) < busy:
            return round(time.monotonic() - t0, 2)
    return round(limit_s + 1.0, 2)


def run_bench(quick: bool = False, per_kind: int | None = None, repeats: int | None = None,
              workers: int = 8, only: list[str] | None = None) -> dict:
    per_kind = per_kind or (3 if quick else 50)
    repeats = repeats or (1 if quick else 3)
    story = QUICK_STORY if quick else STORY
    with ExitStack() as stack:
        redis_url = stack.enter_context(_redis())
        url, pid = stack.enter_context(_gateway(redis_url))
        hostile = Hostile(url, story)
        kinds = hostile.kinds()
        if redis_url is None:
            kinds = {k: v for k, v in kinds.items() if k not in ("batch_of_100_stories", "job_events_flood")}
        if only:
            kinds = {k: v for k, v in kinds.items() if k in only}
        # warm-up: lazy imports and caches of the normal path and of every refusal path, so that
        # the memory figure compares like with like (a first GLB imports pygltflib, for one)
        _normal(url, story)
        for fn in kinds.values():
            fn()
        _wait_idle(pid, DEADLINE_S)
        quiet = [_normal(url, story) for _ in range(repeats)]
        _log(f"quiet generate: median {statistics.median(quiet):.2f} s")
        time.sleep(1.0)
        rss_before = _proc_rss_mb(pid)
        cpu_before = _proc_cpu_s(pid)
        answers: dict[str, list[tuple[object, str, float]]] = {k: [] for k in kinds}
        lock = threading.Lock()
        stop = threading.Event()

        def fire(kind: str) -> None:
            t0 = time.perf_counter()
            try:
                status, etype = kinds[kind]()
            except Exception as exc:  # noqa: BLE001 - a transport failure is an answer too
                status, etype = f"failed: {type(exc).__name__}", ""
            with lock:
                answers[kind].append((status, etype, time.perf_counter() - t0))

        attacked: list[float] = []

        def normal_side_by_side() -> None:
            while not stop.is_set() and len(attacked) < repeats:
                attacked.append(_normal(url, story))

        started = time.monotonic()
        with ThreadPoolExecutor(max_workers=workers) as pool:
            jobs = [pool.submit(fire, k) for _ in range(per_kind) for k in kinds]  # interleaved kinds
            side = threading.Thread(target=normal_side_by_side)
            time.sleep(0.5)  # the attack is under way
            side.start()
            for j in jobs:
                j.result()
            stop.set()
            side.join()
        attack_s = time.monotonic() - started
        _log(f"{sum(len(v) for v in answers.values())} hostile requests in {attack_s:.1f} s")
        idle_s = _wait_idle(pid, DEADLINE_S)
        time.sleep(0.5)
        rss_after = _proc_rss_mb(pid)
        alive = httpx.get(url + "/readyz", timeout=5).status_code == 200
        cpu_attack = _proc_cpu_s(pid) - cpu_before

    def summary(rows: list[tuple[object, str, float]]) -> dict:
        seen: dict[str, int] = {}
        for status, etype, _ in rows:
            name = f"{status} {etype}".strip()
            seen[name] = seen.get(name, 0) + 1
        return {"answers": seen, "slowest_s": round(max((r[2] for r in rows), default=0.0), 3),
                "median_s": round(statistics.median([r[2] for r in rows]), 3) if rows else 0.0}

    quiet_s = statistics.median(quiet)
    attacked_s = statistics.median(attacked) if attacked else float("nan")
    return {
        "quick": quick,
        "per_kind": per_kind,
        "workers": workers,
        "story_chars": len(story),
        "quiet_generate_s": round(quiet_s, 3),
        "attacked_generate_s": round(attacked_s, 3),
        "attacked_runs_s": [round(x, 3) for x in attacked],
        "ratio": round(attacked_s / quiet_s, 2),
        "attack_wall_s": round(attack_s, 2),
        "gateway_cpu_during_attack_s": round(cpu_attack, 2),
        "cpu_idle_after_s": idle_s,
        "deadline_s": DEADLINE_S,
        "rss_before_mb": round(rss_before, 1),
        "rss_after_mb": round(rss_after, 1),
        "rss_change_pct": round(100.0 * (rss_after - rss_before) / rss_before, 1) if rss_before else None,
        "still_serves": alive,
        "kinds": {k: summary(v) for k, v in answers.items()},
        "redis": redis_url is not None,
        "machine": f"{os.cpu_count()}-core {os.uname().machine}, python {sys.version.split()[0]}",
    }
