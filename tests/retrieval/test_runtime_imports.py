"""The retrieval service runs without its training code: importing its app, the gateway and the
CLI's generate path loads nothing from services.retrieval.training (it imports torch to train)."""

from __future__ import annotations

import subprocess
import sys

CHECK = """
import sys
import services.retrieval.app, services.retrieval.domain.artifacts, gateway.app, gateway.pipeline.factory
import storymotion.commands.gateway
loaded = sorted(m for m in sys.modules if m.startswith("services.retrieval.training"))
print(",".join(loaded))
"""


def test_runtime_imports_no_training_code() -> None:
    out = subprocess.run([sys.executable, "-c", CHECK], capture_output=True, text=True, timeout=120, check=True)
    assert out.stdout.strip() == "", out.stdout
