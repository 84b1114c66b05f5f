"""Tests of cranectl.io.results: table layout, CSV and JSON round trips, atomic files and dirs."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from cranectl import atomic as res
from cranectl.analysis.metrics import Metrics
from cranectl.atomic import atomic_output_dir
from cranectl.io.results import (
    TRAJECTORY_COLUMNS,
    read_trajectory_csv,
    trajectory_table,
    write_json,
    write_trajectory_csv,
)
from cranectl.model.contact import AIR, SLIDE, STICK
from cranectl.model.coordinates import INPUT_NAMES
from cranectl.model.crane_model import OUTPUT_SHAPES, CoordinateLayout
from cranectl.simulation.result import SimulationResult

N_T = 201


def _result() -> SimulationResult:
    """Every output distinct: output k, component j -> (k + 1) sin(t + j) 10^(k mod 7 - 3)."""
    rng = np.random.default_rng(7)
    t = np.linspace(0.0, 20.0, N_T)
    names = CoordinateLayout(2, 1).names
    outputs = {}
    for k, (name, (rows, _)) in enumerate(OUTPUT_SHAPES.items()):
        value = np.column_stack([(k + 1) * np.sin(t + j) * 10.0 ** (k % 7 - 3) for j in range(rows)])
        outputs[name] = value[:, 0] if rows == 1 else value
    outputs["support_forces"] = rng.normal(size=(N_T, 3, 4))
    states = rng.normal(size=(N_T, 2 * len(names)))
    modes = np.select([t < 8.0, t < 12.0], [AIR, STICK], SLIDE)
    return SimulationResult(
        t=t,
        states=states,
        inputs=rng.normal(size=(N_T, 6)),
        outputs=outputs,
        coordinate_names=names,
        modes=modes,
        events=(),
        slew_end=15.0,
        method="rk4",
        success=True,
        status="ok",
    )


def test_drive_inputs_by_name() -> None:
    # each name reads its own column of the (N, 6) inputs, in the order the model takes u (coordinates.INPUT_NAMES)
    result = _result()
    columns = {name: result.input(name) for name in INPUT_NAMES}
    assert list(columns) == ["phi_w", "phi_w_dot", "alpha_w", "alpha_w_dot", "l", "l_dot"]
    for k, values in enumerate(columns.values()):
        np.testing.assert_array_equal(values, result.inputs[:, k])
    with pytest.raises(KeyError, match="no drive input 'psi'; the inputs are phi_w, phi_w_dot"):
        result.input("psi")


def test_columns_and_table() -> None:
    r = _result()
    names, table = trajectory_table(r)
    modal = ["eta_y1", "eta_y2", "eta_z1"]
    feet = ["support_fz1", "support_fz2", "support_fz3", "support_fz4"]
    assert names == [n for n, _ in TRAJECTORY_COLUMNS] + modal + feet
    assert names[:6] == ["t", "phi_w", "phi_w_dot", "phi", "psi", "alpha"]
    assert names[23] == "contact_mode"
    assert dict(TRAJECTORY_COLUMNS)["rope_force"] == "N"
    assert table.shape == (N_T, len(TRAJECTORY_COLUMNS) + 3 + 4)

    def col(name: str) -> np.ndarray:
        return table[:, names.index(name)]

    np.testing.assert_array_equal(col("t"), r.t)
    np.testing.assert_array_equal(col("phi_w"), r.inputs[:, 0])
    np.testing.assert_array_equal(col("phi_w_dot"), r.inputs[:, 1])
    for i, c in enumerate("xyz"):
        np.testing.assert_array_equal(col(f"load_{c}"), r.outputs["load"][:, i])
        np.testing.assert_array_equal(col(f"tip_{c}"), r.outputs["tip"][:, i])
        np.testing.assert_array_equal(col(f"chassis_{c}"), r.outputs["chassis_position"][:, i])
        np.testing.assert_array_equal(col(f"chassis_r{c}"), r.outputs["chassis_angles"][:, i])
    for name in (
        "phi",
        "psi",
        "alpha",
        "eta",
        "eta_s",
        "rope_force",
        "cylinder_force",
        "rope_stretch",
    ):
        np.testing.assert_array_equal(col(name), r.outputs[name])
    np.testing.assert_array_equal(col("contact_mode"), r.modes)
    # modal coordinates are the states at their index in the coordinate layout (8, 9, 10)
    for k, name in enumerate(modal):
        np.testing.assert_array_equal(col(name), r.states[:, 8 + k])
    # each foot's column is the Z component (index 2) of its support force
    for i, name in enumerate(feet):
        np.testing.assert_array_equal(col(name), r.outputs["support_forces"][:, 2, i])


def test_a_result_without_support_forces_has_no_foot_columns() -> None:
    r = _result()
    bare = SimulationResult(**{**r.__dict__, "outputs": {k: v for k, v in r.outputs.items() if k != "support_forces"}})
    names, table = trajectory_table(bare)
    assert not [n for n in names if n.startswith("support_fz")]
    assert table.shape == (N_T, len(TRAJECTORY_COLUMNS) + 3)


def test_csv_round_trip(tmp_path: Path) -> None:
    r = _result()
    path = tmp_path / "trajectory.csv"
    write_trajectory_csv(path, r)
    names, table = trajectory_table(r)
    assert path.read_text().splitlines()[0] == ",".join(names)
    back = read_trajectory_csv(path)
    assert list(back) == names
    for i, name in enumerate(names):
        # %.10g keeps 10 significant digits
        np.testing.assert_allclose(back[name], table[:, i], rtol=6e-10, atol=1e-300)
    assert set(np.unique(back["contact_mode"])) == {AIR, STICK, SLIDE}
    assert [p.name for p in tmp_path.iterdir()] == ["trajectory.csv"]


def test_csv_rejects_inconsistent_file(tmp_path: Path) -> None:
    path = tmp_path / "bad.csv"
    path.write_text("t,x\n1,2,3\n")
    with pytest.raises(ValueError, match="columns"):
        read_trajectory_csv(path)


def test_failed_write_keeps_old_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = tmp_path / "trajectory.csv"
    path.write_text("old\n")

    def broken_replace(src: str, dst: str) -> None:
        raise OSError("disk full")

    monkeypatch.setattr(res.os, "replace", broken_replace)
    with pytest.raises(OSError, match="disk full"):
        write_trajectory_csv(path, _result())
    assert path.read_text() == "old\n"
    assert [p.name for p in tmp_path.iterdir()] == ["trajectory.csv"]


def test_json_nan_and_numpy(tmp_path: Path) -> None:
    path = tmp_path / "out.json"
    data = {
        "b": np.float64("nan"),
        "a": [1.0, float("inf"), -float("inf"), np.int64(3)],
        "c": {"arr": np.array([[1.5, np.nan], [2.0, 3.0]]), "flag": np.bool_(True), "s": "x"},
        "metrics": Metrics(0.1, 0.02, 1.3, 0.7, 1.2, 0.8, float("nan"), 15.0).to_dict(),
        "path": Path("/tmp/x"),
    }
    write_json(path, data)
    text = path.read_text()
    assert "NaN" not in text and "Infinity" not in text
    back = json.loads(text)
    assert back["b"] is None
    assert back["a"] == [1.0, None, None, 3]
    assert back["c"] == {"arr": [[1.5, None], [2.0, 3.0]], "flag": True, "s": "x"}
    assert back["metrics"]["sway_period_s"] is None
    assert back["path"] == "/tmp/x"
    assert list(back) == sorted(back)
    assert text.splitlines()[1].startswith('  "a"')  # indent 2
    assert [p.name for p in tmp_path.iterdir()] == ["out.json"]


def test_json_rejects_unknown_types(tmp_path: Path) -> None:
    with pytest.raises(TypeError, match="object"):
        write_json(tmp_path / "x.json", {"x": object()})
    assert not any(tmp_path.iterdir())


def _snapshot(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def _old_dir(tmp_path: Path) -> Path:
    out = tmp_path / "run"
    (out / "sub").mkdir(parents=True)
    (out / "a.txt").write_text("old a")
    (out / "sub" / "b.bin").write_bytes(os.urandom(64))
    return out


def test_atomic_dir_success_replaces_everything(tmp_path: Path) -> None:
    out = _old_dir(tmp_path)
    with atomic_output_dir(out) as tmp:
        assert tmp.parent == tmp_path and tmp != out and tmp.is_dir()
        assert not any(tmp.iterdir())
        (tmp / "new.txt").write_text("new")
        assert (out / "a.txt").read_text() == "old a"  # untouched until the block ends
    assert _snapshot(out) == {"new.txt": b"new"}
    assert [p.name for p in tmp_path.iterdir()] == ["run"]


def test_atomic_dir_creates_missing(tmp_path: Path) -> None:
    out = tmp_path / "deep" / "run"
    with atomic_output_dir(out) as tmp:
        (tmp / "x").write_text("1")
    assert _snapshot(out) == {"x": b"1"}
    assert [p.name for p in (tmp_path / "deep").iterdir()] == ["run"]


def test_atomic_dir_exception_leaves_old_intact(tmp_path: Path) -> None:
    out = _old_dir(tmp_path)
    before = _snapshot(out)
    with pytest.raises(RuntimeError, match="boom"), atomic_output_dir(out) as tmp:
        (tmp / "a.txt").write_text("half-written")
        raise RuntimeError("boom")
    assert _snapshot(out) == before
    assert [p.name for p in tmp_path.iterdir()] == ["run"]


def test_atomic_dir_exception_without_old(tmp_path: Path) -> None:
    with pytest.raises(KeyboardInterrupt), atomic_output_dir(tmp_path / "run") as tmp:
        (tmp / "x").write_text("1")
        raise KeyboardInterrupt
    assert not any(tmp_path.iterdir())


def test_atomic_dir_refuses_a_file(tmp_path: Path) -> None:
    target = tmp_path / "run"
    target.write_text("not a dir")
    with pytest.raises(FileExistsError), atomic_output_dir(target):
        pass
    assert target.read_text() == "not a dir"
    assert [p.name for p in tmp_path.iterdir()] == ["run"]


def test_atomic_dir_failed_swap_restores_old(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    out = _old_dir(tmp_path)
    before = _snapshot(out)
    real_rename = os.rename

    def rename(src: str | os.PathLike[str], dst: str | os.PathLike[str]) -> None:
        if Path(src).name.startswith(".run.tmp-"):
            raise OSError("rename failed")
        real_rename(src, dst)

    monkeypatch.setattr(res.os, "rename", rename)
    with pytest.raises(OSError, match="rename failed"), atomic_output_dir(out) as tmp:
        (tmp / "new.txt").write_text("new")
    assert _snapshot(out) == before
    assert [p.name for p in tmp_path.iterdir()] == ["run"]
