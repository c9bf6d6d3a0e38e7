"""The layers, as imports: every import statement of the tree, read with ast (those inside
functions and under TYPE_CHECKING too), held to the rules of ../shared/GUIDE.md "Layers".

- runtime/ is the ground floor: it imports none of the packages that stand on it.
- storymotion/ (the command line) is the top floor: no product package imports it.
- A service never imports another service.
- The gateway imports the services only where it assembles the embedded pipeline
  (gateway/pipeline/factory.py); the in-process stage clients it hands them to
  (gateway/pipeline/inprocess.py) name their types, for the type checker only.
- The gateway's request limits import neither the validation nor the pipeline.
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PRODUCT = ("proto", "motioncore", "motiondb", "runtime", "services", "gateway", "evaluation", "bench", "scripts",
           "storymotion")
SERVICES = ("scheduler", "retrieval", "blender")
# Packages above the ground floor: runtime may import proto and motioncore only.
ABOVE_RUNTIME = ("motiondb", "services", "gateway", "evaluation", "bench", "scripts", "storymotion", "tests")
EMBEDDED_FACTORY = "gateway/pipeline/factory.py"
EMBEDDED_CLIENTS = "gateway/pipeline/inprocess.py"


def _type_checking_lines(tree: ast.Module) -> set[int]:
    """Line numbers of the statements under `if TYPE_CHECKING:`."""
    lines: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and isinstance(node.test, ast.Name | ast.Attribute):
            name = node.test.id if isinstance(node.test, ast.Name) else node.test.attr
            if name == "TYPE_CHECKING":
                for stmt in node.body:
                    lines.update(range(stmt.lineno, (stmt.end_lineno or stmt.lineno) + 1))
    return lines


def imports(path: Path, root: Path | None = None) -> Iterator[tuple[str, int, bool]]:
    """(imported module, line, type-only) for every import in `path` (relative imports resolved
    from its place under `root`)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    typing_only = _type_checking_lines(tree)
    package = path.relative_to(root or ROOT).with_suffix("").parts[:-1]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name, node.lineno, node.lineno in typing_only
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = ".".join(package[: len(package) - node.level + 1])
                module = f"{base}.{node.module}" if node.module else base
            else:
                module = node.module or ""
            names = [module] if node.module else [f"{module}.{a.name}" for a in node.names]
            for name in names:
                yield name, node.lineno, node.lineno in typing_only


def python_files(*folders: str) -> Iterator[Path]:
    for folder in folders:
        for path in sorted((ROOT / folder).rglob("*.py")):
            if "node_modules" not in path.parts and "__pycache__" not in path.parts:
                yield path


def _top(module: str) -> str:
    return module.split(".", 1)[0]


def _rel(path: Path) -> str:
    return path.relative_to(ROOT).as_posix()


def test_the_ground_floor_imports_nothing_above_it() -> None:
    bad = [f"{_rel(p)}:{line} imports {m}" for p in python_files("runtime")
           for m, line, _ in imports(p) if _top(m) in ABOVE_RUNTIME]
    assert not bad, bad


def test_nothing_imports_the_command_line() -> None:
    outside = [f for f in PRODUCT if f != "storymotion"]
    bad = [f"{_rel(p)}:{line} imports {m}" for p in python_files(*outside)
           for m, line, _ in imports(p) if _top(m) == "storymotion"]
    assert not bad, bad


def test_no_service_imports_another() -> None:
    bad = []
    for service in SERVICES:
        for path in python_files(f"services/{service}"):
            for module, line, _ in imports(path):
                parts = module.split(".")
                if parts[0] in ("gateway", "evaluation", "bench", "storymotion"):
                    bad.append(f"{_rel(path)}:{line} imports {module}")
                elif parts[0] == "services" and (len(parts) < 2 or parts[1] != service):
                    bad.append(f"{_rel(path)}:{line} imports {module}")
    assert not bad, bad


def test_the_gateway_imports_services_only_in_the_embedded_factory() -> None:
    bad = []
    for path in python_files("gateway"):
        rel = _rel(path)
        for module, line, type_only in imports(path):
            if _top(module) != "services" or rel == EMBEDDED_FACTORY or (rel == EMBEDDED_CLIENTS and type_only):
                continue
            bad.append(f"{rel}:{line} imports {module}")
    assert not bad, bad


def test_the_request_limits_stand_below_the_validation() -> None:
    """gateway.validation checks requests with gateway.security.limits; the limits import
    neither the validation nor the pipeline that runs it (the pipeline is built with them)."""
    path = ROOT / "gateway/security/limits.py"
    bad = [f"{_rel(path)}:{line} imports {m}" for m, line, _ in imports(path)
           if m == "gateway.validation" or m.startswith(("gateway.validation.", "gateway.pipeline"))]
    assert not bad, bad


def test_the_reader_sees_every_kind_of_import(tmp_path: Path) -> None:
    """The rules above hold only if `imports` finds imports inside functions, under
    TYPE_CHECKING and relative ones: a file with each is read back whole."""
    probe = tmp_path / "services" / "scheduler" / "probe.py"
    probe.parent.mkdir(parents=True)
    probe.write_text("from typing import TYPE_CHECKING\nimport storymotion.cli\nif TYPE_CHECKING:\n"
                     "    from gateway import app\ndef f():\n    from services.retrieval import domain\n"
                     "from .domain import scheduler\n", encoding="utf-8")
    found = {(m, t) for m, _, t in imports(probe, tmp_path)}
    assert {("storymotion.cli", False), ("gateway", True), ("services.retrieval", False),
            ("services.scheduler.domain", False)} <= found, found
