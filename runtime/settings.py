"""One base for every settings class: the STORYMOTION_ prefix, and a warning for a mistyped variable.

Each settings class reads only its own fields and ignores the rest (`extra="ignore"`: the
gateway and the services share one environment), so a typo such as STORYMOTION_DB_DIRR was
silently ignored. The first time a settings class is built, any STORYMOTION_ variable that no
settings class and no script knows is named once in a warning, with the nearest known name.
Known = the fields of every settings class (the modules in SETTINGS_MODULES that import here;
a container image may hold only its own service) plus OTHER_KNOWN (read by scripts, compose
files and tests, not by a settings class).
"""

from __future__ import annotations

import difflib
import importlib
import os
import warnings
from typing import Any, ClassVar

from pydantic_settings import BaseSettings, SettingsConfigDict

PREFIX = "STORYMOTION_"

# Every module that defines a StoryMotionSettings subclass (imported by name: no service imports another).
SETTINGS_MODULES = (
    "motiondb.settings",
    "runtime.server_limits",
    "runtime.service_auth",
    "services.scheduler.settings",
    "services.retrieval.settings",
    "services.blender.settings",
    "gateway.settings",
    "gateway.jobs.settings",
    "gateway.security.settings",
)

# Read outside the settings classes: compose/Makefile/container scripts, the CLI, tests and benches.
OTHER_KNOWN = frozenset({
    "STORYMOTION_MOCAP", "STORYMOTION_MOCAP_ATTRIBUTION", "STORYMOTION_MOCAP_LICENCE",
    "STORYMOTION_BASE_IMAGE", "STORYMOTION_REDIS_IMAGE", "STORYMOTION_REDIS_PORT",
    "STORYMOTION_BUILD_NETWORK", "STORYMOTION_PIP_INDEX_URL", "STORYMOTION_TORCH_INDEX_URL",
    "STORYMOTION_DEBIAN_MIRROR", "STORYMOTION_DB_HOST_DIR", "STORYMOTION_CONTAINERS_WORK",
    "STORYMOTION_GATEWAY_PORT", "STORYMOTION_GATEWAY_HOST", "STORYMOTION_SCHEDULER_PORT",
    "STORYMOTION_SCHEDULER_HOST", "STORYMOTION_RETRIEVAL_PORT", "STORYMOTION_RETRIEVAL_HOST",
    "STORYMOTION_BLENDER_PORT", "STORYMOTION_BLENDER_HOST", "STORYMOTION_LLM_VENV",
    "STORYMOTION_TEST_PICK_DELAY_S", "STORYMOTION_WEB_REQUIRE_FULL", "STORYMOTION_CHROMIUM",
    "STORYMOTION_BENCH_BLEND_METHOD", "STORYMOTION_WORKERS", "STORYMOTION_WORKER_PIPELINE_FACTORY",
    "STORYMOTION_WORKER_HEALTH_FILE", "STORYMOTION_REDIS",
})


class StoryMotionSettings(BaseSettings):
    """Base of every settings class: STORYMOTION_ prefix, other classes' variables ignored, typos warned."""

    model_config = SettingsConfigDict(env_prefix=PREFIX, extra="ignore")

    _registry: ClassVar[list[type[StoryMotionSettings]]] = []
    _checked: ClassVar[set[str]] = set()  # names looked up already, known or warned

    def __init_subclass__(cls, **kwargs: Any) -> None:  # noqa: ANN401 - pydantic's class keywords, passed on
        super().__init_subclass__(**kwargs)
        StoryMotionSettings._registry.append(cls)

    def __init__(self, **values: Any) -> None:  # noqa: ANN401 - field values of any type, as BaseSettings
        super().__init__(**values)
        warn_unknown_variables()


def known_variables(*, import_all: bool = True) -> set[str]:
    """Every STORYMOTION_ name a settings class or a script reads: of the classes loaded so far, or
    (import_all) of every module in SETTINGS_MODULES that this image holds."""
    if import_all:
        for name in SETTINGS_MODULES:
            try:
                importlib.import_module(name)
            except ImportError:  # this image does not hold that package
                continue
    names = set(OTHER_KNOWN)
    for cls in StoryMotionSettings._registry:
        for field, info in cls.model_fields.items():
            names.add(PREFIX + field.upper())
            if isinstance(info.alias, str):
                names.add(PREFIX + info.alias.upper())
    return names


def warn_unknown_variables(environ: dict[str, str] | None = None) -> list[str]:
    """Warn once per variable about STORYMOTION_ names nobody reads; returns the names warned now."""
    env = os.environ if environ is None else environ
    unknown = sorted(k for k in env if k.upper().startswith(PREFIX) and k.upper() not in StoryMotionSettings._checked)
    if not unknown:
        return []
    # The classes loaded so far know most names; the other modules are imported (once: the names
    # checked are remembered) only when a name is left over, so a service rarely loads the gateway's.
    known = known_variables(import_all=False)
    if any(k.upper() not in known for k in unknown):
        known = known_variables()
    warned = []
    for key in unknown:
        StoryMotionSettings._checked.add(key.upper())
        if key.upper() in known:
            continue
        near = difflib.get_close_matches(key.upper(), sorted(known), n=1, cutoff=0.6)
        hint = f"; did you mean {near[0]}?" if near else ""
        warnings.warn(f"environment variable {key} is not read by any StoryMotion setting{hint}",
                      UserWarning, stacklevel=3)
        warned.append(key)
    return warned
