"""The 30 fps rate is written once, as motioncore.CANONICAL_FPS.

Every other place that means "the database's frame rate" or "the default frame rate" takes
that constant (or the database's `fps`); a second `30.0` drifts the day one of them changes.
The scan reads the source with `ast`, so comments and docstrings may still say "30 fps".
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import motioncore

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("proto", "motioncore", "motiondb", "services", "gateway", "evaluation", "bench", "storymotion", "scripts")
THE_DEFINITION = ("motioncore/__init__.py", "CANONICAL_FPS = 30.0")
# A 30.0 in arithmetic that is not a frame rate: (file, the line as written), with the reason.
NOT_A_FRAME_RATE = {
    # a coefficient of the quintic that zero_velocity fits
    (
        "services/blender/domain/baselines.py",
        "B = (3.0 * a0 * t_end**2 + 16.0 * v0 * t_end + 30.0 * x0) / (2.0 * t_end**4)",
    ),
}


def _is_field(node: ast.AST | None) -> bool:
    func = node.func if isinstance(node, ast.Call) else None
    return isinstance(func, ast.Name | ast.Attribute) and ast.unparse(func).split(".")[-1] == "Field"


def _bound_name(node: ast.AST, parents: dict[ast.AST, ast.AST]) -> str | None:
    """The name a value is bound to (an assignment, a pydantic Field, a keyword, a parameter's
    default), through a conditional; None when it is part of an expression."""
    child, parent = node, parents.get(node)
    while parent is not None:
        if isinstance(parent, ast.keyword):
            if not (parent.arg == "default" and _is_field(parents.get(parent))):
                return parent.arg
        elif isinstance(parent, ast.Assign):
            return " ".join(ast.unparse(t) for t in parent.targets)
        elif isinstance(parent, ast.AnnAssign):
            return ast.unparse(parent.target)
        elif isinstance(parent, ast.arguments):
            positional = [*parent.posonlyargs, *parent.args]
            pairs = [*zip(positional[len(positional) - len(parent.defaults):], parent.defaults, strict=True),
                     *zip(parent.kwonlyargs, parent.kw_defaults, strict=True)]
            return next(arg.arg for arg, default in pairs if default is child)
        elif not (
            (isinstance(parent, ast.IfExp) and child is not parent.test)
            or (_is_field(parent) and (parent.args[:1] == [child] or isinstance(child, ast.keyword)))
        ):
            return None  # part of an expression
        child, parent = parent, parents.get(parent)
    return None


def _names_fps(node: ast.AST, parents: dict[ast.AST, ast.AST]) -> bool:
    """Whether the statement around `node` uses a name that says fps (`fps > 30`)."""
    while node in parents and not isinstance(node, ast.stmt):
        node = parents[node]
    names = (getattr(n, "id", None) or getattr(n, "attr", None) or getattr(n, "arg", None) for n in ast.walk(node))
    return any(isinstance(name, str) and "fps" in name.lower() for name in names)


def thirties(path: Path) -> list[str]:
    """Places in `path` that write 30 as a frame rate: bound to a name that says fps, or in an
    expression (a float 30.0 anywhere, an int 30 in a statement that uses an fps name)."""
    source = path.read_text(encoding="utf-8")
    tree = ast.parse(source)
    lines = source.splitlines()
    parents = {child: parent for parent in ast.walk(tree) for child in ast.iter_child_nodes(parent)}
    rel = path.relative_to(ROOT).as_posix()
    found = []
    for node in ast.walk(tree):
        if not isinstance(node, ast.Constant) or type(node.value) not in (int, float) or node.value != 30:
            continue
        text = lines[node.lineno - 1].strip()
        name = _bound_name(node, parents)
        if name is not None:
            rate = "fps" in name.lower()
        else:
            rate = isinstance(node.value, float) or _names_fps(node, parents)
        if rate and (rel, text) != THE_DEFINITION and (rel, text) not in NOT_A_FRAME_RATE:
            found.append((node.lineno, f"{rel}:{node.lineno}: {text}"))
    return [hit for _, hit in sorted(found)]


def test_the_canonical_rate_is_defined_once() -> None:
    assert motioncore.CANONICAL_FPS == 30.0
    found = [hit for package in PACKAGES for path in sorted((ROOT / package).rglob("*.py")) for hit in thirties(path)]
    assert found == [], "use motioncore.CANONICAL_FPS (or the database's fps):\n" + "\n".join(found)


SAMPLE = '''FPS = 30
NATIVE_FPS: float = 30.0
def f(x, fps: float = 30.0, frames: int = 30, *, timeout_s=30.0):
    return x / 30.0
class S:
    scheduler_fps: float = Field(
        default=30.0, description="Plan rate.")
    rate_fps: float = Field(30.0, le=30)
chunk = 30  # frames per message, not a rate
f(1, fps=30.0 if chunk else 24.0)
ok = frame_count(d, 60.0) and fps > 30
"""30 fps in a docstring"""
'''


def test_the_scan_finds_what_it_is_meant_to(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(__import__(__name__, fromlist=["ROOT"]), "ROOT", tmp_path)
    sample = tmp_path / "sample.py"
    sample.write_text(SAMPLE, encoding="utf-8")
    assert [int(hit.split(":")[1]) for hit in thirties(sample)] == [1, 2, 3, 4, 7, 8, 10, 11]
