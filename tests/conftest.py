"""Shared fixtures: where the real mocap and the built database are; the real pipeline."""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
MOCAP = Path(os.environ.get("STORYMOTION_MOCAP", REPO.parent / "shared" / "mocap"))
DB_DIR = Path(os.environ.get("STORYMOTION_DB_DIR", REPO / ".cache" / "storymotion" / "db"))


@pytest.fixture(scope="session")
def mocap_dir() -> Path:
    if not (MOCAP / "bandai-1" / "data").is_dir():
        pytest.skip(f"real mocap not found at {MOCAP} (set STORYMOTION_MOCAP)")
    return MOCAP


@pytest.fixture(scope="session")
def bandai1_files(mocap_dir: Path) -> list[Path]:
    return sorted((mocap_dir / "bandai-1" / "data").glob("*.bvh"))


@pytest.fixture(scope="session")
def motion_db():
    """The full motion database (built by `make db`, which `make test` runs first)."""
    from motiondb import open_database
    from motiondb.database import DatabaseError

    try:
        return open_database(DB_DIR)
    except DatabaseError as exc:
        pytest.skip(f"{exc}")


@pytest.fixture(scope="session")
def real_stages(motion_db):
    """The three real stages in process (scheduler, retrieval matcher, blender), loaded once per
    session for every test folder that uses them (tests/gateway, tests/clients)."""
    from gateway.pipeline.factory import embedded_stages
    from gateway.settings import GatewaySettings

    return embedded_stages(motion_db, GatewaySettings())


@pytest.fixture(scope="session")
def real_pipeline(motion_db, real_stages):
    """The real stages' pipeline, built as the gateway app builds its own: with the gateway's limits."""
    from gateway.pipeline.factory import build_pipeline
    from gateway.security.limits import Limits
    from gateway.security.settings import SecuritySettings
    from gateway.settings import GatewaySettings

    limits = Limits.from_settings(SecuritySettings())
    return build_pipeline(GatewaySettings(gateway_mode="embedded"), real_stages, motion_db, limits)


# In CI (CI=true) a skipped test fails the run unless its reason matches a line of
# tests/allowed_skips.txt (`<regex> # <why it is legitimate in CI>`): a missing tool or artifact
# that CI is meant to have must not turn a test into a silent pass.
ALLOWED_SKIPS = REPO / "tests" / "allowed_skips.txt"


def load_allowed_skips(path: Path = ALLOWED_SKIPS) -> list[re.Pattern[str]]:
    """The allow-list's patterns; a line without its ` # why` is an error, not a silent allowance."""
    patterns = []
    for n, line in enumerate(path.read_text().splitlines(), 1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        pattern, sep, why = line.partition(" # ")
        if not sep or not why.strip():
            raise ValueError(f"{path}:{n}: a skip reason needs its why after ' # ': {line!r}")
        patterns.append(re.compile(pattern.strip()))
    return patterns


def skip_reason(report: pytest.TestReport) -> str:
    longrepr = report.longrepr
    if isinstance(longrepr, tuple) and len(longrepr) == 3:
        return str(longrepr[2]).removeprefix("Skipped: ")
    return str(longrepr)


def unlisted_skips(skips: list[tuple[str, str]], patterns: list[re.Pattern[str]]) -> list[tuple[str, str]]:
    """(test id, reason) of the skips whose reason no pattern matches."""
    return [(nodeid, reason) for nodeid, reason in skips if not any(p.search(reason) for p in patterns)]


_SKIPS: list[tuple[str, str]] = []


def pytest_runtest_logreport(report: pytest.TestReport) -> None:
    if report.skipped and not hasattr(report, "wasxfail"):
        _SKIPS.append((report.nodeid, skip_reason(report)))


def pytest_collectreport(report: pytest.CollectReport) -> None:
    if report.skipped:  # a module-level skip (pytest.skip(..., allow_module_level=True))
        _SKIPS.append((report.nodeid, skip_reason(report)))  # type: ignore[arg-type]


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    if os.environ.get("CI", "").lower() != "true" or not _SKIPS:
        return
    bad = unlisted_skips(_SKIPS, load_allowed_skips())
    if not bad:
        return
    reporter = session.config.pluginmanager.get_plugin("terminalreporter")
    lines = [f"CI: {len(bad)} test(s) skipped for a reason not in {ALLOWED_SKIPS.relative_to(REPO)}:"]
    lines += [f"  {nodeid}: {reason}" for nodeid, reason in bad]
    if reporter is not None:
        reporter.write_line("\n".join(lines), red=True)
    if session.exitstatus in (pytest.ExitCode.OK, pytest.ExitCode.NO_TESTS_COLLECTED):
        session.exitstatus = pytest.ExitCode.TESTS_FAILED
