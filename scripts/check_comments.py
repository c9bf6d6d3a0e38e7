"""Refuse issue numbers in code comments and docstrings (`make lint`).

A comment says why the code is as it is; which issue asked for it is history, and history
lives in the commits and bench/RESULTS.md. Checked: every tracked Python file's comments and
docstrings, and the comment lines of the shell scripts, YAML files, Dockerfiles and Makefile.
Prints each hit as `path:line: text` and exits 1 when there is one.

    .venv/bin/python scripts/check_comments.py
"""

from __future__ import annotations

import ast
import io
import re
import subprocess
import sys
import tokenize
from collections.abc import Iterator
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
ISSUE = re.compile(r"\bissues?\s+#?\d+", re.IGNORECASE)
HASH_LINES = (".sh", ".yml", ".yaml")  # files whose comments are the lines starting with '#'


def python_comments(source: str) -> Iterator[tuple[int, str]]:
    """(line, text) of every comment and docstring of a Python source."""
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type == tokenize.COMMENT:
            yield tok.start[0], tok.string
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            doc = node.body[0] if node.body else None
            if isinstance(doc, ast.Expr) and isinstance(doc.value, ast.Constant) and isinstance(doc.value.value, str):
                for k, text in enumerate(doc.value.value.splitlines()):
                    yield doc.lineno + k, text


def hash_comments(source: str) -> Iterator[tuple[int, str]]:
    for k, line in enumerate(source.splitlines(), start=1):
        at = line.find("#")
        if at >= 0 and (at == 0 or line[at - 1].isspace()):
            yield k, line[at:]


def comments(path: Path) -> Iterator[tuple[int, str]]:
    if path.suffix == ".py":
        yield from python_comments(path.read_text(encoding="utf-8"))
    elif path.suffix in HASH_LINES or path.name in ("Makefile", "Dockerfile"):
        yield from hash_comments(path.read_text(encoding="utf-8"))


def hits(files: list[Path]) -> list[str]:
    out = []
    for path in files:
        for line, text in comments(path):
            if ISSUE.search(text):
                name = path.relative_to(ROOT) if path.is_relative_to(ROOT) else path
                out.append(f"{name}:{line}: {text.strip()}")
    return out


def tracked_files() -> list[Path]:
    listed = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
    return [ROOT / p for p in listed.splitlines() if (ROOT / p).is_file()]


def main() -> int:
    found = hits(tracked_files())
    for hit in found:
        print(hit)
    if found:
        print(f"{len(found)} issue number(s) in comments: say why instead (history goes in commits and "
              "bench/RESULTS.md)", file=sys.stderr)
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
