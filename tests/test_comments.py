"""scripts/check_comments.py (`make lint`): issue numbers in comments and docstrings are refused."""

from __future__ import annotations

from pathlib import Path

from scripts.check_comments import hits, tracked_files


def test_it_finds_issue_numbers_in_comments_and_docstrings_only(tmp_path: Path) -> None:
    code = tmp_path / "sample.py"
    code.write_text('"""Module (Issue 12)."""\n\n'
                    'def f() -> str:\n'
                    '    """Why, not when."""\n'
                    '    return "issue 7 in a string is data"  # see issues 3 and 4\n')
    shell = tmp_path / "sample.sh"
    shell.write_text('echo "#issue 5 is not a comment"\n# issue #9 is\n')
    found = sorted(h.split(": ", 1)[0].rsplit("/", 1)[1] for h in hits([code, shell]))
    assert found == ["sample.py:1", "sample.py:5", "sample.sh:2"], found


def test_the_tree_has_none() -> None:
    assert hits(tracked_files()) == []
