"""The packages import their names on first use (`cranectl.lazy`) and give the same names as eager imports did."""

from __future__ import annotations

import subprocess
import sys
import types
from pathlib import Path

import pytest

import cranectl
import cranectl.simulation


def _fresh(code: str) -> str:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()


def test_import_cranectl_imports_no_stage() -> None:
    loaded = _fresh("import sys, cranectl; print(sorted(m for m in sys.modules if m.startswith('cranectl')))")
    assert loaded == "['cranectl', 'cranectl.lazy']"


@pytest.mark.parametrize("name", cranectl.__all__)
def test_every_curated_name_resolves(name: str) -> None:
    assert getattr(cranectl, name) is not None
    assert name in dir(cranectl)


def test_an_exported_name_wins_over_its_submodule() -> None:
    # `simulate` and `compiled_model` are both a module of cranectl.simulation and a function it exports
    import cranectl.simulation.compiled_model
    import cranectl.simulation.simulate

    assert isinstance(cranectl.simulation.simulate, types.FunctionType)
    assert isinstance(cranectl.simulation.compiled_model, types.FunctionType)
    from cranectl.simulation import simulate

    assert simulate is cranectl.simulate


def test_stages_are_attributes_and_unknown_names_fail() -> None:
    assert cranectl.optimization.__name__ == "cranectl.optimization"
    assert {"optimization", "control", "__version__"} <= set(dir(cranectl))
    with pytest.raises(AttributeError, match="no attribute 'nonexistent'"):
        _ = cranectl.nonexistent


def test_a_lazy_package_of_its_own(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    package = tmp_path / "lazypkg"
    package.mkdir()
    (package / "__init__.py").write_text(
        "from cranectl.lazy import lazy_package\nlazy_package(__name__, {'value': 'part', 'part': 'part'})\n"
    )
    (package / "part.py").write_text("import sys\nvalue = 42\ndef part():\n    return 'function'\nLOADED = True\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    import lazypkg

    assert "lazypkg.part" not in sys.modules  # nothing imported before the first access
    assert lazypkg.value == 42
    assert lazypkg.part() == "function"  # the export, not the module of the same name
    assert dir(lazypkg) == ["part", "value"]
