"""The LLM backend against a real server: llama-cpp-python's OpenAI-compatible server with
SmolLM2-135M-Instruct (`make llm` builds it into .cache/llm-venv, scripts/llm.sh). The server
loads in seconds and both tests take about 20 s, so `make test` runs them wherever `make llm` has
built the venv (its build takes 6 to 21 minutes, which `make test` does not do: without the venv
they skip, an allowed skip). The prompt fits the server's 4,096-token context and the answer
schema gives each kind its own contents, so the 135M model's answers are plans; a story with
two characters is planned clause by clause (llm_cast.py), each verb to its subject."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import time
from pathlib import Path

import httpx
import pytest

from proto.v1.cast import CastPlan
from services.scheduler.domain import Scheduler
from services.scheduler.settings import SchedulerSettings

REPO = Path(__file__).resolve().parents[2]
VENV = Path(os.environ.get("STORYMOTION_LLM_VENV", REPO / ".cache" / "llm-venv"))
PARK = json.loads((REPO / "examples" / "scenes" / "park.json").read_text())
STORY = "She walks to the fountain, then she bows."


@pytest.fixture(scope="module")
def server():
    if not (VENV / "bin" / "python").exists():
        pytest.skip(f"no LLM venv at {VENV} (make llm builds it)")
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    proc = subprocess.Popen(["bash", str(REPO / "scripts" / "llm.sh"), "serve", str(port)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            env={**os.environ, "STORYMOTION_LLM_VENV": str(VENV)})
    url = f"http://127.0.0.1:{port}/v1"
    try:
        deadline = time.monotonic() + 90
        while True:
            try:
                if httpx.get(url + "/models", timeout=2).status_code == 200:
                    break
            except httpx.HTTPError:
                pass
            if proc.poll() is not None or time.monotonic() > deadline:
                pytest.fail("the LLM server did not start (scripts/llm.sh serve)")
            time.sleep(0.5)
        yield url
    finally:
        proc.terminate()
        proc.wait(timeout=20)


def _settings(url: str, **kw) -> SchedulerSettings:
    return SchedulerSettings(llm_url=url, llm_model="smollm2", llm_timeout_s=180, **kw)


def test_the_probe_finds_the_dialect_and_the_answer_is_a_plan(server):
    scheduler = Scheduler(_settings(server))
    plan = scheduler.plan(STORY, PARK, backend="llm")
    assert plan.backend == "llm", plan.warnings
    assert scheduler._llm_dialects == {server: "llama.cpp"}  # the OpenAI form was refused, then kept
    names = {loc["name"] for loc in PARK["locations"]}
    assert plan.segments and all(s.location is None or s.location in names for s in plan.segments)


def test_a_refused_dialect_is_told_apart_from_a_bad_answer(server):
    plan = Scheduler(_settings(server, llm_dialect="openai")).plan(STORY, PARK, backend="llm")
    assert plan.backend == "rules"
    assert any("refused the openai structured-output form" in w for w in plan.warnings), plan.warnings
    plan = Scheduler(_settings(server, llm_dialect="llama.cpp")).plan(STORY, PARK, backend="llm")
    assert plan.backend == "llm", plan.warnings


CAST_STORY = "Anna walks to the bench while Ben runs to the fountain. Then Anna waves at Ben."


def test_a_story_with_two_characters_is_planned_by_the_llm_clause_by_clause(server):
    cast = Scheduler(_settings(server, llm_dialect="llama.cpp")).plan_story(CAST_STORY, PARK, backend="llm")
    assert isinstance(cast, CastPlan) and [m.name for m in cast.characters] == ["Anna", "Ben"]
    assert cast.backend == "llm" and all(m.plan.backend == "llm" for m in cast.characters), cast.warnings
    names = {loc["name"] for loc in PARK["locations"]}
    for member in cast.characters:
        moves = [s for s in member.plan.segments if s.action != "stand"]
        assert moves, member.name  # each character does something of its own
        assert all(s.location is None or s.location in names for s in member.plan.segments)


VERBS_STORY = "Anna waits at the bench while Ben runs to the fountain. Then Ben bows to Anna."


def test_each_verb_of_a_two_character_story_goes_to_its_subject(server):
    cast = Scheduler(_settings(server, llm_dialect="llama.cpp")).plan_story(VERBS_STORY, PARK, backend="llm")
    assert isinstance(cast, CastPlan) and all(m.plan.backend == "llm" for m in cast.characters), cast.warnings
    did = {m.name: {(s.action, s.location) for s in m.plan.segments if s.duration_source != "fill"}
           for m in cast.characters}
    assert ("stand", "bench") in did["Anna"], did  # "waits at the bench": she walks there and waits
    assert ("run", "fountain") in did["Ben"], did
    assert any(action == "bow" for action, _ in did["Ben"]), did
    assert not any(action in ("run", "bow") for action, _ in did["Anna"]), did  # nobody else's verb is hers
    assert ("stand", "bench") not in did["Ben"], did
    assert [(i.kind, i.character, i.other) for i in cast.interactions] == [("face", "Ben", "Anna")]
