"""Side-by-side run of cranectl and the Exudyn model, and the table of their discrepancies.

Per output (eta, load sway, eta_s, chassis z, y, rx): each model's dominant period after the slew, their ratio,
the amplitude ratio after the slew (amplitude = half the peak-to-peak range over [T, t_end]; for the sway the
largest horizontal load-tip distance), the largest difference during [0, T], each model's wall time, and each
model's spectral peak at the other model's dominant period (`spectral_peak`). A further row gives the largest
distance between the two load paths during [0, T].

The acceptance criteria (`CRITERIA`, judged by `judge`): the periods of eta, the load sway and the chassis motions
agree within 0.5 % at each model's dominant component, which must also be a component of the other model's
residue (a residue of two components may peak at either; see `_period_criterion`); during the slew the load
paths agree within 2 cm and eta (about 1) within 0.02; after it the residual sway amplitudes agree within max(5 %
of cranectl's, 0.1 mm) (5 % of a sway-free optimum's 0.05 mm would be 2 micrometres, below the Exudyn model's own
discretisation error: its beam mesh and axial stiffness factor move its residual by up to 0.04 mm) and eta's
residual amplitude within 5 %.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cranectl.analysis.metrics import dominant_period
from cranectl.analysis.plotting import plot_figures
from cranectl.atomic import atomic_write_bytes
from cranectl.drives.drive_set import DriveSet
from cranectl.errors import OptionsError
from cranectl.model.crane import Crane, build_crane
from cranectl.problem.schema import Problem
from cranectl.simulation.result import SimulationResult
from cranectl.simulation.simulate import SimulationOptions, simulate
from cranectl.verify.exudyn_model import ExudynOptions, simulate_exudyn
from cranectl.verify.spectra import spectral_peak

__all__ = [
    "COMPARED",
    "CRITERIA",
    "VERIFY_FIGURES",
    "Criterion",
    "Discrepancy",
    "Verification",
    "compare_results",
    "criteria_markdown",
    "judge",
    "run_verification",
    "table_markdown",
    "write_verification",
]

VERIFY_FIGURES = (
    "fig09_eta",
    "fig10_load_path",
    "fig11_tip_path",
    "fig12_eta_s",
    "fig13_chassis_z",
    "fig14_chassis_y",
    "fig15_chassis_rx",
)


def _sway_xy(r: SimulationResult) -> np.ndarray:
    return np.asarray(r.outputs["load"])[:, :2] - np.asarray(r.outputs["tip"])[:, :2]


def _principal(xy: np.ndarray) -> np.ndarray:
    centred = xy - xy.mean(axis=0)
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    return centred @ vt[0]


# name -> (unit, signal of a result); the sway is handled as a planar vector
COMPARED: dict[str, tuple[str, Callable[[SimulationResult], np.ndarray]]] = {
    "eta": ("-", lambda r: np.asarray(r.outputs["eta"]).reshape(-1)),
    "load_sway": ("m", lambda r: np.linalg.norm(_sway_xy(r), axis=1)),
    "eta_s": ("-", lambda r: np.asarray(r.outputs["eta_s"]).reshape(-1)),
    "chassis_z": ("m", lambda r: np.asarray(r.outputs["chassis_position"])[:, 2]),
    "chassis_y": ("m", lambda r: np.asarray(r.outputs["chassis_position"])[:, 1]),
    "chassis_rx": ("rad", lambda r: np.asarray(r.outputs["chassis_angles"])[:, 0]),
}


@dataclass(frozen=True)
class Discrepancy:
    """One row of the table.

    Attributes
    ----------
    output : str
        Output name (see `COMPARED`), or ``"load_path"``.
    unit : str
        Unit of `max_diff_slew` (and of the signal).
    period_cranectl, period_exudyn : float
        Dominant period after T, s (nan if undefined).
    period_ratio : float
        period_exudyn / period_cranectl, -.
    amplitude_cranectl, amplitude_exudyn : float
        Amplitude after T, in `unit`.
    amplitude_ratio : float
        amplitude_exudyn / amplitude_cranectl, -.
    max_diff_slew : float
        Largest |cranectl - Exudyn| during [0, T], in `unit`.
    wall_cranectl, wall_exudyn : float
        Integration wall time of each model for the whole run, s.
    period_exudyn_at_cranectl, share_exudyn_at_cranectl : float
        Exudyn's spectral peak at cranectl's dominant component (`spectral_peak` within 1/span of it): its
        period, s, and its size relative to Exudyn's dominant one, - (nan where Exudyn has no peak there).
    period_cranectl_at_exudyn, share_cranectl_at_exudyn : float
        cranectl's spectral peak at Exudyn's dominant component, likewise. Where both models' dominant periods
        are the same component these equal the other model's dominant period and 1.
    """

    output: str
    unit: str
    period_cranectl: float
    period_exudyn: float
    period_ratio: float
    amplitude_cranectl: float
    amplitude_exudyn: float
    amplitude_ratio: float
    max_diff_slew: float
    wall_cranectl: float
    wall_exudyn: float
    period_exudyn_at_cranectl: float = float("nan")
    share_exudyn_at_cranectl: float = float("nan")
    period_cranectl_at_exudyn: float = float("nan")
    share_cranectl_at_exudyn: float = float("nan")


# Acceptance limits: relative period difference, -; load path during the slew, m; eta during the slew, -;
# residual sway amplitude: relative, - and absolute floor, m; eta's residual amplitude, relative, -
PERIOD_TOL = 0.005
# Smallest size, relative to a residue's dominant component, of a spectral peak that counts as a component of it:
# above the Hann window's leakage of a component 3 or more frequency resolutions 1/span away (at most 0.85 % of
# it; 3e-7 across the 90 resolutions between the 1.02 s structural and the 7.5 s pendulum components of a 105 s
# residue), below the smallest real component the models' residues share (cranectl's 7.5 s part of the energy
# optimum's chassis_rx residue: 3.3 % of its 1.02 s part, docs/verification.md)
COMPONENT_FLOOR = 0.01
_SAME = 1.0 - 1e-6  # a share this close to 1 is the dominant component itself
LOAD_PATH_TOL = 0.02
ETA_SLEW_TOL = 0.02
SWAY_AMPLITUDE_REL, SWAY_AMPLITUDE_FLOOR = 0.05, 1e-4
ETA_AMPLITUDE_REL = 0.05
PERIOD_OUTPUTS = ("eta", "load_sway", "chassis_z", "chassis_y", "chassis_rx")
CRITERIA = (
    *(f"period {name}" for name in PERIOD_OUTPUTS),
    "load path during the slew",
    "eta during the slew",
    "residual sway amplitude",
    "residual eta amplitude",
)


@dataclass(frozen=True)
class Criterion:
    """One acceptance criterion, judged on a discrepancy table.

    Attributes
    ----------
    name : one of `CRITERIA`
    requirement : the limit in words, e.g. "|Exudyn - cranectl| <= max(5 % of cranectl's, 0.1 mm)"
    measured : the measured value in words
    passed : whether the limit holds (False where the value is undefined)
    """

    name: str
    requirement: str
    measured: str
    passed: bool


def _period_criterion(row: Discrepancy) -> Criterion:
    """Each model's dominant component must be a component of the other model's residue with the same period.

    Where both dominant periods are one component this is |Exudyn / cranectl - 1| <= PERIOD_TOL. A residue of
    two components has a dominant period that depends on their relative size: then each model's dominant
    component is looked up in the other model's spectrum, must stand above the window's leakage there
    (COMPONENT_FLOOR of that model's dominant size) and must have the same period within PERIOD_TOL. How large
    each component is, is the amplitude criteria's concern.
    """
    at_c = abs(row.period_exudyn_at_cranectl / row.period_cranectl - 1.0)  # NaN where either is undefined
    at_e = abs(row.period_exudyn / row.period_cranectl_at_exudyn - 1.0)
    shares = (row.share_exudyn_at_cranectl, row.share_cranectl_at_exudyn)
    passed = bool(at_c <= PERIOD_TOL and at_e <= PERIOD_TOL and min(shares) >= COMPONENT_FLOOR)
    requirement = (
        f"|Exudyn / cranectl - 1| <= {100 * PERIOD_TOL:g} % at each model's spectral peak, a component of the "
        f"other's (>= {100 * COMPONENT_FLOOR:g} % of its largest)"
    )
    if shares[0] >= _SAME and shares[1] >= _SAME:  # both peaks are the same component
        measured = f"{row.period_exudyn:.6g} s / {row.period_cranectl:.6g} s: {100 * at_c:.3g} %"
    else:
        measured = (
            f"two components: at cranectl's peak {row.period_cranectl:.6g} s Exudyn "
            f"{row.period_exudyn_at_cranectl:.6g} s ({100 * at_c:.3g} %, {_share(shares[0])} of its largest); at "
            f"Exudyn's peak {row.period_exudyn:.6g} s cranectl {row.period_cranectl_at_exudyn:.6g} s "
            f"({100 * at_e:.3g} %, {_share(shares[1])} of its largest)"
        )
    return Criterion(f"period {row.output}", requirement, measured, passed)


def _share(value: float) -> str:
    return "no peak" if not math.isfinite(value) else f"{100 * value:.3g} %"


def judge(rows: tuple[Discrepancy, ...]) -> tuple[Criterion, ...]:
    """The acceptance criteria (`CRITERIA`, in that order) judged on the rows of `compare_results`."""
    by = {r.output: r for r in rows}
    out = [_period_criterion(by[name]) for name in PERIOD_OUTPUTS]
    path = by["load_path"].max_diff_slew
    out.append(
        Criterion(
            "load path during the slew",
            f"max |Exudyn - cranectl| <= {1000 * LOAD_PATH_TOL:g} mm",
            f"{1000 * path:.3g} mm",
            bool(path <= LOAD_PATH_TOL),
        )
    )
    eta = by["eta"].max_diff_slew
    out.append(
        Criterion(
            "eta during the slew",
            f"max |Exudyn - cranectl| <= {ETA_SLEW_TOL:g}",
            f"{eta:.3g}",
            bool(eta <= ETA_SLEW_TOL),
        )
    )
    sway = by["load_sway"]
    diff = abs(sway.amplitude_exudyn - sway.amplitude_cranectl)
    limit = max(SWAY_AMPLITUDE_REL * sway.amplitude_cranectl, SWAY_AMPLITUDE_FLOOR)
    out.append(
        Criterion(
            "residual sway amplitude",
            f"|Exudyn - cranectl| <= max({100 * SWAY_AMPLITUDE_REL:g} % of cranectl's, "
            f"{1000 * SWAY_AMPLITUDE_FLOOR:g} mm)",
            f"{1000 * sway.amplitude_exudyn:.4g} mm - {1000 * sway.amplitude_cranectl:.4g} mm: "
            f"{1000 * diff:.3g} mm (limit {1000 * limit:.3g} mm)",
            bool(diff <= limit),
        )
    )
    eta_row = by["eta"]
    rel = abs(eta_row.amplitude_ratio - 1.0)
    out.append(
        Criterion(
            "residual eta amplitude",
            f"|Exudyn / cranectl - 1| <= {100 * ETA_AMPLITUDE_REL:g} %",
            f"{eta_row.amplitude_exudyn:.4g} / {eta_row.amplitude_cranectl:.4g}: {100 * rel:.3g} %",
            bool(rel <= ETA_AMPLITUDE_REL),
        )
    )
    return tuple(out)


def criteria_markdown(criteria: tuple[Criterion, ...]) -> str:
    """The judged criteria as a Markdown table, with a closing line: all pass or which fail."""
    lines = ["| criterion | requirement | measured | result |", "|---|---|---|---|"]
    for c in criteria:
        cells = (c.name, c.requirement, c.measured, "pass" if c.passed else "FAIL")
        lines.append("| " + " | ".join(cell.replace("|", "\\|") for cell in cells) + " |")
    failed = [c.name for c in criteria if not c.passed]
    lines.append("")
    lines.append("All criteria pass." if not failed else f"Failed: {', '.join(failed)}.")
    return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class Verification:
    """Both runs, their discrepancy table and its judged criteria."""

    cranectl: SimulationResult
    exudyn: SimulationResult
    rows: tuple[Discrepancy, ...]

    @property
    def criteria(self) -> tuple[Criterion, ...]:
        """The acceptance criteria judged on `rows` (`judge`)."""
        return judge(self.rows)

    def row(self, output: str) -> Discrepancy:
        """The row of one output."""
        for r in self.rows:
            if r.output == output:
                return r
        raise KeyError(f"no row {output!r}; rows: {', '.join(r.output for r in self.rows)}")


def _ratio(a: float, b: float) -> float:
    return b / a if math.isfinite(a) and math.isfinite(b) and a != 0 else float("nan")


def _on_grid(t: np.ndarray, t_src: np.ndarray, x: np.ndarray) -> np.ndarray:
    if x.ndim == 1:
        return np.interp(t, t_src, x)
    return np.column_stack([np.interp(t, t_src, x[:, k]) for k in range(x.shape[1])])


def compare_results(cranectl: SimulationResult, exudyn: SimulationResult) -> tuple[Discrepancy, ...]:
    """The discrepancy rows of two results of the same manoeuvre (Exudyn's resampled onto cranectl's grid).

    Parameters
    ----------
    cranectl, exudyn : SimulationResult
        Need outputs load, tip, eta, eta_s, chassis_position, chassis_angles; the same slew end T.

    Returns
    -------
    tuple of Discrepancy
    """
    t = np.asarray(cranectl.t, float)
    t_e = np.asarray(exudyn.t, float)
    t_slew = float(cranectl.slew_end)
    if t_e[-1] < t[-1] - 1e-9 or t_e[0] > t[0] + 1e-9:
        raise ValueError(f"the Exudyn run covers {t_e[0]:g}..{t_e[-1]:g} s, cranectl's {t[0]:g}..{t[-1]:g} s")
    during = t <= t_slew + 1e-9
    after = t >= t_slew - 1e-9
    if np.count_nonzero(after) < 4:
        raise OptionsError(
            f"too few samples after the slew end T = {t_slew:g} s to compare residual motion; simulate longer"
        )
    rows = []
    for name, (unit, signal) in COMPARED.items():
        a = signal(cranectl)
        b = _on_grid(t, t_e, signal(exudyn))
        if name == "load_sway":
            # The period of a planar sway is that of its projection on the main direction
            x_a = _principal(_sway_xy(cranectl)[after])
            x_b = _principal(_on_grid(t, t_e, _sway_xy(exudyn))[after])
            amp_a, amp_b = float(np.max(a[after])), float(np.max(b[after]))
        else:
            x_a, x_b = a[after], b[after]
            amp_a, amp_b = 0.5 * float(np.ptp(a[after])), 0.5 * float(np.ptp(b[after]))
        p_a, p_b = dominant_period(t[after], x_a), dominant_period(t[after], x_b)
        e_at_c, c_at_e = spectral_peak(t[after], x_b, p_a, p_b), spectral_peak(t[after], x_a, p_b, p_a)
        rows.append(
            Discrepancy(
                output=name,
                unit=unit,
                period_cranectl=p_a,
                period_exudyn=p_b,
                period_ratio=_ratio(p_a, p_b),
                amplitude_cranectl=amp_a,
                amplitude_exudyn=amp_b,
                amplitude_ratio=_ratio(amp_a, amp_b),
                max_diff_slew=float(np.max(np.abs(a[during] - b[during]))),
                wall_cranectl=cranectl.wall_s,
                wall_exudyn=exudyn.wall_s,
                period_exudyn_at_cranectl=e_at_c.period,
                share_exudyn_at_cranectl=e_at_c.share,
                period_cranectl_at_exudyn=c_at_e.period,
                share_cranectl_at_exudyn=c_at_e.share,
            )
        )
    load_a = np.asarray(cranectl.outputs["load"])
    load_b = _on_grid(t, t_e, np.asarray(exudyn.outputs["load"]))
    nan = float("nan")
    rows.append(
        Discrepancy(
            output="load_path",
            unit="m",
            period_cranectl=nan,
            period_exudyn=nan,
            period_ratio=nan,
            amplitude_cranectl=nan,
            amplitude_exudyn=nan,
            amplitude_ratio=nan,
            max_diff_slew=float(np.max(np.linalg.norm(load_a[during] - load_b[during], axis=1))),
            wall_cranectl=cranectl.wall_s,
            wall_exudyn=exudyn.wall_s,
        )
    )
    return tuple(rows)


def run_verification(
    problem: Problem,
    drives: DriveSet,
    t_end: float,
    *,
    cranectl_options: SimulationOptions | None = None,
    exudyn_options: ExudynOptions | None = None,
    crane: Crane | None = None,
) -> Verification:
    """Run cranectl (CVODES by default) and the Exudyn model on the same drives and compare them.

    Parameters
    ----------
    problem : Problem
    drives : DriveSet
        The slewing drive (absolute phi_w, rad); hoist and luff held.
    t_end : float
        End of the simulated time, s (>= the slew end T).
    cranectl_options, exudyn_options : optional
        Integrator settings of each model; cranectl's default is CVODES with the problem's tolerances.
    crane : Crane, optional
        The problem's crane if already built (`cranectl.crane.build_crane`).

    Returns
    -------
    Verification
    """
    if not (math.isfinite(t_end) and t_end >= drives.end):
        raise ValueError(f"t_end must be at least the slew end T = {drives.end:g} s, got {t_end}")
    crane = crane if crane is not None else build_crane(problem)
    s = problem.simulation
    c_opts = cranectl_options or SimulationOptions(method="cvodes", rtol=s.rtol, atol=s.atol, output_step=s.output_step)
    e_opts = exudyn_options or ExudynOptions(output_step=c_opts.output_step)
    c_res = simulate(crane.model, crane.static, drives, t_end, c_opts)
    if not c_res.success:
        raise RuntimeError(f"cranectl simulation failed ({c_res.status}): {c_res.message}")
    e_res = simulate_exudyn(problem, drives, crane.static.l0, crane.static.l_u0, t_end, e_opts).result
    return Verification(cranectl=c_res, exudyn=e_res, rows=compare_results(c_res, e_res))


_COLUMNS = (
    "output",
    "unit",
    "period_cranectl",
    "period_exudyn",
    "period_ratio",
    "amplitude_cranectl",
    "amplitude_exudyn",
    "amplitude_ratio",
    "max_diff_slew",
    "wall_cranectl",
    "wall_exudyn",
    "period_exudyn_at_cranectl",
    "share_exudyn_at_cranectl",
    "period_cranectl_at_exudyn",
    "share_cranectl_at_exudyn",
)


def _fmt(x: float | str) -> str:
    if isinstance(x, str):
        return x
    return "n/a" if not math.isfinite(x) else f"{x:.6g}"


def table_markdown(rows: tuple[Discrepancy, ...], t_slew: float) -> str:
    """The table as Markdown (periods in s, ratios Exudyn / cranectl)."""
    head = (
        "| output | period cranectl (s) | period Exudyn (s) | ratio | amplitude after T cranectl | "
        f"amplitude after T Exudyn | ratio | max diff 0-{t_slew:g} s | unit |"
    )
    lines = [head, "|" + "---|" * 9]
    for r in rows:
        cells = (
            r.output,
            r.period_cranectl,
            r.period_exudyn,
            r.period_ratio,
            r.amplitude_cranectl,
            r.amplitude_exudyn,
            r.amplitude_ratio,
            r.max_diff_slew,
            r.unit,
        )
        lines.append("| " + " | ".join(_fmt(c) for c in cells) + " |")
    if rows:
        lines.append("")
        lines.append(
            f"Wall time of the integration: cranectl {rows[0].wall_cranectl:.2f} s, Exudyn {rows[0].wall_exudyn:.2f} s."
        )
    return "\n".join(lines) + "\n"


def write_verification(verification: Verification, out_dir: Path, *, dpi: int = 120) -> list[Path]:
    """Write discrepancies.csv, discrepancies.md and the side-by-side figures fig09-fig15 into `out_dir`.

    Returns
    -------
    list of Path
        The files written.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(_COLUMNS)
    for r in verification.rows:
        writer.writerow([_fmt(getattr(r, c)) for c in _COLUMNS])
    paths = [out_dir / "discrepancies.csv", out_dir / "discrepancies.md"]
    atomic_write_bytes(paths[0], buffer.getvalue().encode())
    md = table_markdown(verification.rows, float(verification.cranectl.slew_end))
    md += "\n## Criteria\n\n" + criteria_markdown(verification.criteria)
    atomic_write_bytes(paths[1], md.encode())
    results = {"cranectl": verification.cranectl, "Exudyn": verification.exudyn}
    return paths + plot_figures(results, out_dir, dpi=dpi, stems=VERIFY_FIGURES)
