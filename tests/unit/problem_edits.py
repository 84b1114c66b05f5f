"""Helpers of the problem-file tests: the reference file's text, an edited copy of it, and the expected error."""

from __future__ import annotations

from pathlib import Path

import pytest

from cranectl.problem.files import default_problem_path, load_problem
from cranectl.problem.schema import ProblemError

GOOD_TEXT = default_problem_path().read_text(encoding="utf-8")


def write_edited(
    tmp_path: Path, *edits: tuple[str, str], name: str = "bad.toml", text: str = GOOD_TEXT, extra: str = ""
) -> Path:
    """Write `text` (the reference file) with each (old, new) edit applied and `extra` appended; each old must
    occur once."""
    for old, new in edits:
        assert text.count(old) == 1, f"edit target not unique: {old!r}"
        text = text.replace(old, new)
    path = tmp_path / name
    path.write_text(text + extra, encoding="utf-8")
    return path


def expect_error(path: Path, key: str, fragment: str = "") -> ProblemError:
    with pytest.raises(ProblemError) as info:
        load_problem(path)
    err = info.value
    assert err.key == key
    assert err.source == str(path)
    assert str(err).startswith(f"{path}: {key}: " if key else f"{path}: ")
    assert ": : " not in str(err)
    assert fragment.lower() in err.reason.lower()
    return err
