"""A game server's calls through the client that openapi-python-client generated from the
gateway's /openapi.json (tests/clients/test_openapi_clients.py runs it in the generator's venv,
which has the client's dependencies: httpx, attrs, python-dateutil; not the project's code).

    python openapi_python_calls.py CLIENT_PARENT_DIR BASE_URL   ->  one JSON object on stdout

CLIENT_PARENT_DIR holds storymotion_client (generated as is) and storymotion_client_glb (generated
with the README's content_type_overrides, which types GET /v1/character.glb as bytes).
"""

from __future__ import annotations

import json
import sys
import time

sys.path.insert(0, sys.argv[1])
BASE_URL = sys.argv[2]

import httpx  # noqa: E402
from storymotion_client import Client  # noqa: E402
from storymotion_client.api.generate import generate  # noqa: E402
from storymotion_client.api.jobs import create_jobs, get_job, get_job_result  # noqa: E402
from storymotion_client.models import (  # noqa: E402
    ErrorEnvelope,
    FramesMessage,
    GenerateRequest,
    GenerateRequestFormat,
    GenerateResult,
    JobCreated,
    JobCreateOne,
    JobPublic,
    JobSpec,
    JobSpecFormat,
    JobStatus,
    PlanMessage,
)

STORY = "He walks to the fountain. He waves his right hand."
METHOD = "inertialization"  # needs no trained checkpoint
client = Client(base_url=BASE_URL, timeout=httpx.Timeout(120.0), raise_on_unexpected_status=True)
out: dict = {}

# 1. generate, the whole result as JSON
result = generate.sync(client=client, body=GenerateRequest(
    story=STORY, scene_name="park", blend_method=METHOD, format_=GenerateRequestFormat.JSON))
assert isinstance(result, GenerateResult), result
out["generate"] = {"nframes": result.nframes, "frames": len(result.frames), "fps": result.fps,
                   "joints": result.skeleton.joint_names, "segments": len(result.plan.segments),
                   "picks": len(result.picks), "first_frame": result.frames[0].to_dict(),
                   "attribution": result.attribution}

# 2. a job: submit, poll, result
created = create_jobs.sync(client=client, body=JobCreateOne(request=JobSpec(
    story=STORY, scene_name="park", blend_method=METHOD, format_=JobSpecFormat.JSON)))
assert isinstance(created, JobCreated), created
job_id = created.jobs[0].id
statuses = [created.jobs[0].status.value]
deadline = time.monotonic() + 180
while True:
    job = get_job.sync(job_id, client=client)
    assert isinstance(job, JobPublic), job
    if statuses[-1] != job.status.value:
        statuses.append(job.status.value)
    if job.status in (JobStatus.COMPLETE, JobStatus.FAILED, JobStatus.CANCELLED) or time.monotonic() > deadline:
        break
    time.sleep(0.2)
job_result = get_job_result.sync(job_id, client=client)
assert isinstance(job_result, GenerateResult), job_result
out["job"] = {"id": job_id, "created": created.created, "statuses": statuses, "format": job.format_.value,
              "report_nframes": job.report.nframes if job.report else None, "nframes": job_result.nframes,
              "frames": len(job_result.frames), "first_frame": job_result.frames[0].to_dict()}

# 3. errors, parsed into the envelope model
bad = generate.sync(client=client, body=GenerateRequest(story=STORY, scene_name="park", fps=1000.0))
missing = get_job.sync("nosuchjob", client=client)
assert isinstance(bad, ErrorEnvelope) and isinstance(missing, ErrorEnvelope), (bad, missing)
out["errors"] = {"422": bad.error.to_dict(), "404": missing.error.to_dict()}

# 4. the NDJSON stream (a raw body) through the client's httpx, its lines as the generated models
body = GenerateRequest(story=STORY, scene_name="park", blend_method=METHOD).to_dict()
with client.get_httpx_client().stream("POST", "/v1/generate", json=body) as response:
    lines = response.iter_lines()
    plan = PlanMessage.from_dict(json.loads(next(lines)))
    kinds = [plan.type_]
    for line in lines:
        kinds.append(json.loads(line)["type"])
        if kinds[-1] == "frames":
            frames = FramesMessage.from_dict(json.loads(line))
            break
out["stream"] = {"kinds": kinds, "plan_nframes": plan.nframes, "joints": len(plan.skeleton.joint_names),
                 "first_frame": frames.frames[0].to_dict()}
# 5. the character GLB, through a client generated with content_type_overrides (README): bytes
from storymotion_client_glb import Client as GlbClient  # noqa: E402
from storymotion_client_glb.api.meta import get_character_glb  # noqa: E402
from storymotion_client_glb.types import File  # noqa: E402

glb = get_character_glb.sync(client=GlbClient(base_url=BASE_URL, timeout=httpx.Timeout(120.0)))
assert isinstance(glb, File), glb
data = glb.payload.read()
out["character_glb"] = {"magic": data[:4].decode("latin-1"), "bytes": len(data)}
print(json.dumps(out))
