"""Write the Scene JSON Schema: `python -m services.scheduler.schema` -> proto/schemas/scene.schema.json.

The file is generated from the pydantic model `proto.v1.plan.Scene`; a test fails when they
drift apart.
"""

from __future__ import annotations

import json
from pathlib import Path

from proto.v1.plan import Scene

SCHEMA_PATH = Path(__file__).resolve().parents[2] / "proto" / "schemas" / "scene.schema.json"


def scene_json_schema() -> dict:
    schema = Scene.model_json_schema()
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "$id": "https://storymotion.dev/schemas/v1/scene.schema.json",
        **schema,
    }


def render() -> str:
    return json.dumps(scene_json_schema(), indent=2, sort_keys=True) + "\n"


if __name__ == "__main__":
    SCHEMA_PATH.parent.mkdir(parents=True, exist_ok=True)
    SCHEMA_PATH.write_text(render())
    print(SCHEMA_PATH)
