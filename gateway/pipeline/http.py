"""Stage clients over HTTP (distributed mode).

Rules: every call has a connect timeout and a read timeout; only idempotent calls are retried
(planning and matching are pure functions of their input, readiness and vocabulary are
GETs), and only on a failure to connect or a timeout before any result was received — a
stream that broke half-way is never replayed. A stage that cannot be reached becomes
`StageUnavailable` (HTTP 503 + Retry-After, naming the stage). Whatever a stage answers with an
error (an HTTP answer, retrieval's in-band line, the blender's error message) is read back into
its kind (proto.v1.errors.received_error) and goes through the mapper the in-process clients
use (gateway.errors.from_stage), so it reads as the same failure met in process: a 4xx keeps
its status, type and field; a stage not ready is StageUnavailable; its internal error is the
502 StageFailed. Every call carries what is left of the request's deadline (proto.v1.deadline);
a stage whose work it cut answers 503 deadline_exceeded, relayed as it is.

The blender is reached over a WebSocket (`/v1/blend/stream`): segments go out as retrieval
makes them and frames come back while later segments are still being matched, which a
request/response POST cannot do (the client sends the whole body before reading).
"""

from __future__ import annotations

import json
import logging
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from typing import TypeVar
from urllib.parse import urlsplit

import httpx
from pydantic import ValidationError
from websockets.exceptions import ConnectionClosed, InvalidHandshake, InvalidURI
from websockets.sync.client import ClientConnection, connect

from gateway.errors import GatewayError, StageFailed, StageUnavailable, from_stage
from gateway.pipeline.deadline import bounded, remaining, stage_headers
from gateway.pipeline.inprocess import PrefetchedPicks
from gateway.pipeline.resolve import Resolver, resolving_transport
from gateway.pipeline.stages import Backend
from gateway.settings import GatewaySettings
from proto.v1.blend import (
    BlendSegment,
    BlendStreamEnd,
    BlendStreamError,
    BlendStreamMessageError,
    BlendStreamSegment,
    BlendStreamStart,
    parse_blend_stream_reply,
)
from proto.v1.cast import CastPlan
from proto.v1.common import ErrorBody, ErrorEnvelope
from proto.v1.errors import InBandError, StageError, received_error, validation_error
from proto.v1.frames import FrameChunk, decode_frame_chunk
from proto.v1.plan import GaitSpeed, Plan, PlanRequest, Scene
from proto.v1.plan_input import PlanInput, PlanInputRequest
from proto.v1.retrieval import BusyClip, MatchRequest, Pick, StartPose

log = logging.getLogger("storymotion.gateway.http")
T = TypeVar("T")
_JSON = {"content-type": "application/json"}
_TRANSIENT = (httpx.ConnectError, httpx.ConnectTimeout, httpx.ReadTimeout, httpx.RemoteProtocolError, httpx.PoolTimeout)


class _HttpStage:
    name = "stage"

    def __init__(self, base_url: str, settings: GatewaySettings, transport: httpx.BaseTransport | None = None) -> None:
        self.base_url = base_url.rstrip("/")
        self.settings = settings
        timeout = httpx.Timeout(settings.read_timeout_s, connect=settings.connect_timeout_s)
        token = settings.token()
        self.auth_headers = {"Authorization": f"Bearer {token}"} if token else {}
        # Host names are resolved within the connect timeout (getaddrinfo itself has none).
        self.resolver = Resolver()
        self.client = httpx.Client(base_url=self.base_url, timeout=timeout,
                                   transport=transport or resolving_transport(self.resolver), headers=self.auth_headers)

    def close(self) -> None:
        self.client.close()

    def _unavailable(self, detail: str) -> StageUnavailable:
        return StageUnavailable(self.name, f"{detail} ({self.base_url})", self.settings.retry_after_s)

    def _unreachable(self, exc: BaseException) -> StageUnavailable:
        """The 503 for a stage that could not be reached: what failed and what to check, never
        the error's own text (a resolver's, a socket's, a library's: not ours to hand out); the
        detail is logged here."""
        log.warning("%s stage at %s unreachable: %s: %s", self.name, self.base_url, type(exc).__name__, exc)
        s, env = self.settings, f"STORYMOTION_{self.name.upper()}_URL"
        runs = f"check that the {self.name} service runs and that {env} names it"
        if isinstance(exc, httpx.ConnectTimeout | TimeoutError):  # ResolveTimeout is a TimeoutError
            what = (f"no connection within the connect timeout of {s.connect_timeout_s:g} s (its host name did "
                    f"not resolve in time, or the host did not answer); {runs}")
        elif isinstance(exc, httpx.ReadTimeout):
            what = (f"no answer within the read timeout of {s.read_timeout_s:g} s; check the {self.name} "
                    "service's load and its log")
        elif isinstance(exc, httpx.PoolTimeout):
            what = "no free connection to it within the timeout (this gateway has too many requests open to it)"
        elif isinstance(exc, InvalidURI):
            what = f"{env} is not a usable URL"
        elif isinstance(exc, httpx.RemoteProtocolError | InvalidHandshake):
            what = f"it closed the connection without an answer; check the {self.name} service's log, and {runs}"
        else:  # ConnectError, OSError: refused, unreachable, unknown host name
            what = f"the connection failed (refused, or the host name is unknown); {runs}"
        return StageUnavailable(self.name, what, s.retry_after_s)

    def _relay(self, error: StageError) -> GatewayError:
        """An error the stage reported, as the gateway reports it (gateway.errors.from_stage)."""
        return from_stage(self.name, error, self.settings.retry_after_s)

    def _timeout(self) -> httpx.Timeout:
        """The configured timeouts, cut to what is left of the request's deadline (gateway.pipeline.deadline)."""
        s = self.settings
        return httpx.Timeout(bounded(s.read_timeout_s), connect=bounded(s.connect_timeout_s))

    def _past_deadline(self) -> StageUnavailable | None:
        left = remaining()
        if left is not None and left <= 0:
            return self._unavailable(f"no answer within the request's deadline of {self.settings.stage_deadline_s:g} s")
        return None

    def _idempotent(
        self, fn: Callable[[httpx.Timeout], T], transient: tuple[type[BaseException], ...] = _TRANSIENT
    ) -> T:
        """Run fn(timeout), retrying the `transient` failures (connection failures and timeouts)
        `settings.retries` times, within the request's deadline."""
        attempts = 1 + max(0, self.settings.retries)
        for attempt in range(attempts):
            late = self._past_deadline()
            if late is not None:
                raise late
            try:
                return fn(self._timeout())
            except transient as exc:
                late = self._past_deadline()
                if late is not None:
                    raise late from exc
                if attempt == attempts - 1:
                    raise self._unreachable(exc) from exc
                log.warning("%s: %s, retrying (%d/%d)", self.name, exc, attempt + 1, attempts - 1)
                time.sleep(bounded(self.settings.retry_backoff_s * (attempt + 1)))
        raise AssertionError("unreachable")

    def _check(self, response: httpx.Response) -> httpx.Response:
        if response.status_code < 400:
            return response
        if not response.is_stream_consumed:
            response.read()
        try:
            body: ErrorBody | None = ErrorEnvelope.model_validate_json(response.content).error
        except ValidationError:
            body = None  # not the envelope (a proxy's page): its first words stand for the message
        message = body.message if body is not None else response.text[:200] or f"HTTP {response.status_code}"
        if response.status_code in (401, 403):  # the gateway's fault, not the caller's
            raise StageFailed(f"the {self.name} stage refused the gateway's service token "
                              f"(STORYMOTION_SERVICE_TOKEN): {message}")
        raise self._relay(received_error(
            response.status_code, body or ErrorBody(type=f"{self.name}_error", message=message)))

    def ready(self) -> bool:
        try:
            return self.client.get("/readyz", timeout=bounded(self.settings.connect_timeout_s)).status_code == 200
        except httpx.HTTPError:
            return False


class HttpScheduler(_HttpStage):
    name = "scheduler"

    def __init__(self, base_url: str, settings: GatewaySettings, transport: httpx.BaseTransport | None = None,
                 gait_speeds: list[GaitSpeed] | None = None) -> None:
        super().__init__(base_url, settings, transport)
        self.gait_speeds = gait_speeds  # the database's measured speeds, sent with every plan

    def plan(
        self, story: str, scene: Scene, backend: Backend, vocabulary: list[str] | None,
        gait_speeds: list[GaitSpeed] | None = None,
    ) -> Plan:
        plan = self.plan_story(story, scene, backend, vocabulary, gait_speeds)
        if isinstance(plan, CastPlan):
            raise GatewayError(f"the story has {len(plan.characters)} characters; this call plans one",
                               field="story", status=422, type="validation_error")
        return plan

    def plan_story(
        self, story: str, scene: Scene, backend: Backend, vocabulary: list[str] | None,
        gait_speeds: list[GaitSpeed] | None = None,
    ) -> Plan | CastPlan:
        """The scheduler's answer: a Plan, or a CastPlan (kind 'cast') for a story with several characters."""
        speeds = gait_speeds if gait_speeds is not None else self.gait_speeds
        body = PlanRequest(
            story=story, scene=scene, backend=backend, vocabulary=vocabulary, gait_speeds=speeds
        ).model_dump_json()
        response = self._check(self._idempotent(
            lambda timeout: self.client.post("/v1/plan", content=body, headers=_JSON | stage_headers(),
                                             timeout=timeout)))
        head = response.content[:200]  # a CastPlan states its kind second, after its version
        if b'"kind":"cast"' in head or b'"kind": "cast"' in head:
            return CastPlan.model_validate_json(response.content)
        return Plan.model_validate_json(response.content)  # 5x faster than json() + validate on long plans

    def plan_input(
        self, plan: PlanInput, scene: Scene, vocabulary: list[str] | None, gait_speeds: list[GaitSpeed] | None = None,
    ) -> Plan:
        speeds = gait_speeds if gait_speeds is not None else self.gait_speeds
        body = PlanInputRequest(plan=plan, scene=scene, vocabulary=vocabulary, gait_speeds=speeds).model_dump_json()
        response = self._check(self._idempotent(
            lambda timeout: self.client.post("/v1/plan/input", content=body, headers=_JSON | stage_headers(),
                                             timeout=timeout)))
        return Plan.model_validate_json(response.content)


class _HttpPickStream:
    def __init__(self, stage: HttpRetrieval, response: httpx.Response) -> None:
        self.stage = stage
        self.response = response
        self.started = False

    def __iter__(self) -> Iterator[Pick]:
        try:
            for line in self.response.iter_lines():
                if not line.strip():
                    continue
                item = json.loads(line)
                if "error" in item:  # in band, after the 200
                    raise self.stage._relay(self._in_band(item))
                self.started = True
                yield Pick.model_validate(item)
        except httpx.ReadTimeout as exc:
            if not self.started:  # nothing came yet: the stage hangs (503), as for its first answer
                raise self.stage._unavailable("no pick within the request's deadline") from exc
            raise StageFailed(f"the retrieval stage timed out after {self.stage.settings.read_timeout_s} s") from exc
        except (httpx.RemoteProtocolError, httpx.ReadError) as exc:
            raise StageFailed(f"the retrieval stream broke ({type(exc).__name__})") from exc
        finally:
            self.response.close()

    def close(self) -> None:
        self.response.close()

    @staticmethod
    def _in_band(item: dict) -> StageError:
        try:
            return InBandError.model_validate(item).stage_error()
        except ValidationError as exc:
            raise StageFailed(f"the retrieval stage sent an error line outside the protocol "
                              f"({validation_error(exc.errors()).message})") from None


class HttpRetrieval(_HttpStage):
    name = "retrieval"

    def match(
        self, plan: Plan, seed: int, start: StartPose | None = None, exclude: list[BusyClip] | None = None
    ) -> PrefetchedPicks:
        # a long plan: skip the dict round trip; no busy clips: the body as before
        body = MatchRequest(plan=plan, seed=seed, start=start, exclude=exclude or []).model_dump_json(
            include=None if exclude else {"plan", "seed", "start"})

        def open_stream(timeout: httpx.Timeout) -> httpx.Response:
            request = self.client.build_request("POST", "/v1/match", content=body, headers=_JSON | stage_headers(),
                                                timeout=timeout)
            return self.client.send(request, stream=True)

        response = self._check(self._idempotent(open_stream))
        return PrefetchedPicks(_HttpPickStream(self, response))

    def vocabulary(self) -> list[str]:
        response = self._check(self._idempotent(lambda timeout: self.client.get("/v1/vocabulary", timeout=timeout)))
        data = response.json()
        if isinstance(data, dict):
            self._model_version = data.get("model_version")
        return list(data["captions"] if isinstance(data, dict) else data)

    def model_version(self) -> str | None:
        """The service's retrieval model version (GET /v1/vocabulary); None if it does not say."""
        if getattr(self, "_model_version", None) is None:
            self.vocabulary()
        return getattr(self, "_model_version", None)


class HttpBlender(_HttpStage):
    name = "blender"
    methods_ttl_s = 30.0  # a restarted blender may have other methods (its checkpoint came or went)
    _methods: tuple[float, list[str]] | None = None

    def methods(self) -> list[str] | None:
        """The blender's methods (GET /v1/blend/info, cached methods_ttl_s); None if it cannot say."""
        now = time.monotonic()
        if self._methods is not None and now - self._methods[0] < self.methods_ttl_s:
            return self._methods[1]
        response = self._idempotent(lambda timeout: self.client.get("/v1/blend/info", timeout=timeout))
        if response.status_code == 503:
            self._check(response)  # down or loading: the 503 naming the blender
        try:
            methods = list(response.json().get("methods") or []) if response.status_code == 200 else []
        except (ValueError, AttributeError):
            methods = []
        if not methods:
            return None  # it cannot say: the first frames will tell
        self._methods = (now, methods)
        return methods

    def info(self) -> dict | None:
        """GET /v1/blend/info (its checkpoint names the model version of a result); None if it cannot say."""
        response = self._check(self._idempotent(lambda timeout: self.client.get("/v1/blend/info", timeout=timeout)))
        try:
            return response.json()
        except ValueError:
            return None

    @property
    def ws_url(self) -> str:
        return self.base_url.replace("https://", "wss://").replace("http://", "ws://") + "/v1/blend/stream"

    def _connect(self) -> ClientConnection:
        return self._idempotent(self._connect_once, (OSError, TimeoutError, InvalidHandshake, InvalidURI))

    def _connect_once(self, timeout: httpx.Timeout) -> ClientConnection:
        # The socket is ours so that resolving the name keeps to the connect timeout too.
        budget, started = timeout.connect or bounded(self.settings.connect_timeout_s), time.monotonic()
        url = urlsplit(self.ws_url)
        port = url.port or (443 if url.scheme == "wss" else 80)
        sock = self.resolver.connect(url.hostname or "", port, budget)
        sock.settimeout(None)
        # `connect(...)` is a context manager (websockets >= 17 warns otherwise); the
        # connection it enters is closed by `_frames`.
        return connect(self.ws_url, sock=sock, open_timeout=max(0.001, budget - (time.monotonic() - started)),
                       max_size=2**26, additional_headers=self.auth_headers | stage_headers()).__enter__()

    def blend(self, segments: Iterable[BlendSegment], method: str, transition_frames: int) -> Iterator[FrameChunk]:
        try:  # the blender would refuse it with the same error; no socket is needed to say so
            start = BlendStreamStart.model_validate({"method": method, "transition_frames": transition_frames})
        except ValidationError as exc:
            raise self._relay(validation_error(exc.errors())) from None
        ws = self._connect()  # eagerly: a blender that is down is a 503 before the response starts
        try:
            ws.send(start.model_dump_json())
        except ConnectionClosed as exc:
            said = self._last_word(ws)  # a blender that refuses at once (not ready) says why, then closes
            ws.close()
            if said is not None:
                raise self._relay(said) from None
            raise self._unavailable(f"closed the connection (code {getattr(exc.rcvd, 'code', 'none')})") from exc
        return self._frames(ws, iter(segments))

    @staticmethod
    def _last_word(ws: ClientConnection) -> StageError | None:
        """The error message a closed connection received before its close, if it was one."""
        try:
            message = ws.recv(timeout=0)
            reply = parse_blend_stream_reply(message) if isinstance(message, str) else None
        except (ConnectionClosed, TimeoutError, BlendStreamMessageError):
            return None
        return reply.stage_error() if isinstance(reply, BlendStreamError) else None

    def _frames(self, ws: ClientConnection, segments: Iterator[BlendSegment]) -> Iterator[FrameChunk]:
        # A sender thread feeds segments as retrieval makes them (it owns `segments` and closes
        # it); this generator yields frames the moment they arrive, so a slow pick never holds
        # back frames the blender has already made. A failure on the sending side (a retrieval
        # error) closes the socket and is raised here.
        failures: list[BaseException] = []
        stop = threading.Event()

        def send_all() -> None:
            try:
                for segment in segments:
                    if stop.is_set():
                        return
                    ws.send(BlendStreamSegment(segment=segment).model_dump_json())
                ws.send(BlendStreamEnd().model_dump_json())
            except ConnectionClosed:
                pass  # the blender closed (it said why) or we did (cancelled)
            except BaseException as exc:  # noqa: BLE001 - handed to the receiving side
                failures.append(exc)
                ws.close()
            finally:
                close = getattr(segments, "close", None)
                if close is not None:
                    close()

        sender = threading.Thread(target=send_all, name="blender-sender", daemon=True)
        sender.start()
        got_frames = False
        try:
            while True:
                try:
                    message = ws.recv(timeout=bounded(self.settings.read_timeout_s))
                except TimeoutError:
                    if not got_frames and remaining() is not None:  # the first frames, within the deadline
                        raise self._unavailable("no frames within the request's deadline") from None
                    raise StageFailed(f"the blender stage timed out after {self.settings.read_timeout_s} s") from None
                if isinstance(message, bytes):
                    got_frames = True
                    yield decode_frame_chunk(message)
                    continue
                try:
                    reply = parse_blend_stream_reply(message)
                except BlendStreamMessageError as exc:
                    # our own protocol parser's words (the field it missed), not the blender's text
                    raise StageFailed(f"the blender sent a message outside the protocol: {exc}") from None
                if isinstance(reply, BlendStreamError):
                    raise self._relay(reply.stage_error())
                return  # BlendStreamDone
        except ConnectionClosed as exc:
            sender.join(timeout=1.0)
            if failures:
                raise failures[0] from None
            raise StageFailed(f"the blender connection closed (code {getattr(exc.rcvd, 'code', 'none')})") from exc
        finally:
            stop.set()
            ws.close()
            # A sender blocked on the next pick wakes when the pick stream is closed (the
            # generation does that next); it is a daemon and finishes on its own.
            sender.join(timeout=0.2)
