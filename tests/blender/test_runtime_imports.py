"""The service runs without its training code: importing the blender app, the gateway and the
CLI's generate path loads nothing from services.blender.training."""

from __future__ import annotations

import subprocess
import sys

CHECK = """
import sys
import services.blender.app, gateway.app, gateway.pipeline.factory, storymotion.commands.gateway
loaded = sorted(m for m in sys.modules if m.startswith("services.blender.training"))
print(",".join(loaded))
"""


def test_runtime_imports_no_training_code():
    out = subprocess.run([sys.executable, "-c", CHECK], capture_output=True, text=True, timeout=120, check=True)
    assert out.stdout.strip() == "", out.stdout
