"""The settings base: every settings class shares it, and a mistyped STORYMOTION_ variable is named once."""

from __future__ import annotations

import importlib
import warnings

import pytest

from runtime import settings as base


@pytest.fixture(autouse=True)
def _fresh_warned(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(base.StoryMotionSettings, "_checked", set())


def test_every_settings_module_uses_the_base() -> None:
    for name in base.SETTINGS_MODULES:
        importlib.import_module(name)
    modules = {cls.__module__ for cls in base.StoryMotionSettings._registry}
    assert set(base.SETTINGS_MODULES) <= modules
    for cls in base.StoryMotionSettings._registry:
        assert cls.model_config["env_prefix"] == "STORYMOTION_" and cls.model_config["extra"] == "ignore"


def test_mistyped_variable_warns_once_with_the_nearest_name(monkeypatch: pytest.MonkeyPatch) -> None:
    from motiondb.settings import DatabaseSettings
    from services.scheduler.settings import SchedulerSettings

    monkeypatch.setenv("STORYMOTION_DB_DIRR", "/tmp/db")
    with pytest.warns(UserWarning, match=r"STORYMOTION_DB_DIRR .*did you mean STORYMOTION_DB_DIR\?"):
        SchedulerSettings()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        DatabaseSettings()  # once per variable, not once per class


def test_known_variables_do_not_warn(monkeypatch: pytest.MonkeyPatch) -> None:
    from gateway.settings import GatewaySettings

    monkeypatch.setenv("STORYMOTION_DB_DIR", "/tmp/db")  # a field of another class (DatabaseSettings)
    monkeypatch.setenv("STORYMOTION_REDIS_URL", "redis://127.0.0.1:6379/0")
    monkeypatch.setenv("STORYMOTION_GATEWAY_PORT", "8000")  # read by compose, not by a settings class
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        GatewaySettings()


def test_unrelated_name_warns_without_a_guess(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("STORYMOTION_QQQQQQQQQQQQQQQQQQQQ", "1")
    with pytest.warns(UserWarning) as record:
        assert base.warn_unknown_variables() == ["STORYMOTION_QQQQQQQQQQQQQQQQQQQQ"]
    assert "did you mean" not in str(record[0].message)
    assert base.warn_unknown_variables() == []


def test_each_name_is_looked_up_once(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("STORYMOTION_DB_DIR", "/tmp/db")
    calls = []
    real = base.known_variables
    monkeypatch.setattr(base, "known_variables", lambda **kw: calls.append(kw) or real(**kw))
    assert base.warn_unknown_variables() == []
    assert base.warn_unknown_variables() == []
    assert len(calls) <= 2  # the first call only (loaded classes, then maybe every module)
