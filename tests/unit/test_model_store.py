"""The model store: a stored model is the built one, a bad file is built again, the key follows the code."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cranectl.model import model_store
from cranectl.model.crane_model import build_model
from cranectl.model.model_store import model_key, stored_model
from cranectl.model.params import Structure

SMALL = Structure(n_feet=4, modes_y=0, modes_z=0)
FUNCTIONS = ("dynamics", "residual", "ode", "outputs")


def test_a_stored_model_is_the_built_one(tmp_path: Path) -> None:
    built = build_model(SMALL)
    first = stored_model(SMALL, tmp_path)  # built and written
    (stored,) = tmp_path.glob("crane_model_*.casadi")
    loaded = stored_model(SMALL, tmp_path)  # read back
    for name in FUNCTIONS:
        # the same expression graphs: also the same C and compiled-library keys downstream
        assert getattr(loaded, name).serialize() == getattr(built, name).serialize() == getattr(first, name).serialize()
    assert loaded.coords == built.coords and loaded.params.names == built.params.names
    assert loaded.params.size == built.params.size and loaded.structure == SMALL
    rng = np.random.default_rng(3)
    x, u, p = rng.normal(size=loaded.n_states), rng.normal(size=6), rng.uniform(1, 2, size=loaded.params.size)
    assert np.array_equal(np.array(loaded.ode(x, u, p)), np.array(built.ode(x, u, p)))
    assert [p.name for p in tmp_path.iterdir()] == [stored.name]  # no temporary file left behind


@pytest.mark.parametrize("content", ["", "not a serialisation", "garbage\0" * 10])
def test_an_unreadable_file_is_built_again_and_replaced(tmp_path: Path, content: str) -> None:
    stored_model(SMALL, tmp_path)
    (stored,) = tmp_path.glob("crane_model_*.casadi")
    good = stored.read_text()
    stored.write_text(content)
    model = stored_model(SMALL, tmp_path)
    assert model.ode.serialize() == build_model(SMALL).ode.serialize()
    assert stored.read_text() == good


def test_the_key_follows_the_structure_the_model_code_and_casadi(monkeypatch: pytest.MonkeyPatch) -> None:
    key = model_key(SMALL)
    assert model_key(Structure(n_feet=4, modes_y=1, modes_z=0)) != key
    assert model_key(Structure(n_feet=3, modes_y=0, modes_z=0)) != key
    monkeypatch.setattr(model_store.ca, "__version__", "0.0.0")
    assert model_key(SMALL) != key
    monkeypatch.undo()
    sources = sorted(Path(model_store.__file__).parent.glob("*.py"))
    assert Path(model_store.__file__) in sources and len(sources) > 5  # every module of the model package


def test_the_key_changes_with_a_model_source(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    package = Path(model_store.__file__).parent
    copy = tmp_path / "model"
    copy.mkdir()
    for path in package.glob("*.py"):
        (copy / path.name).write_bytes(path.read_bytes())
    monkeypatch.setattr(model_store, "__file__", str(copy / "model_store.py"))
    key = model_key(SMALL)
    energies = copy / "energies.py"
    energies.write_text(energies.read_text() + "\n# a change\n")
    assert model_key(SMALL) != key


def test_without_its_sources_the_model_is_built_and_not_stored(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(model_store, "__file__", str(tmp_path / "model" / "model_store.py"))
    model = stored_model(SMALL, tmp_path)
    assert model.ode.serialize() == build_model(SMALL).ode.serialize()
    assert not list(tmp_path.glob("crane_model_*"))


def test_a_stored_model_imports_none_of_the_derivation(tmp_path: Path) -> None:
    # in a fresh interpreter, as a command starts: loading the model imports neither the energies nor Lagrange's
    # equations (`build_model` imports them when it builds)
    stored_model(SMALL, tmp_path)
    derivation = ["cranectl.model.energies", "cranectl.model.lagrange", "cranectl.model.kinematics"]
    code = (
        "import sys\n"
        "from pathlib import Path\n"
        "from cranectl.model.model_store import stored_model\n"
        "from cranectl.model.params import Structure\n"
        f"model = stored_model(Structure(n_feet=4, modes_y=0, modes_z=0), Path({str(tmp_path)!r}))\n"
        f"print(model.n_states > 0, sorted(set({derivation!r}) & set(sys.modules)))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["True", "[]"]
