"""Model Functions as generated C, compiled once with the system's C compiler and cached on disk.

A library is keyed by the SHA-256 of its generated C text, the compiler command, the CPU and CasADi's version: the text
holds the model's structure (feet, jib modes, contact mode, RK4 step) but no parameter values, which stay the
runtime input p, so one build serves every crane of the same structure. Derived Functions that are costly to
form (the collocation NLP's per-point Jacobian and Hessian) are keyed instead by a `Recipe`: what they are
derived from and the code that derives them, so a cached library is loaded without forming them. Libraries live in
``$CRANECTL_CACHE_DIR``, else ``$XDG_CACHE_HOME/cranectl``, else ``~/.cache/cranectl``.

Where no compiler exists or the build fails, `compile_functions` warns once per process and returns the given
Functions unchanged, so callers run in the CasADi VM with the same results.
"""

from __future__ import annotations

import hashlib
import inspect
import os
import platform
import shutil
import subprocess
import tempfile
import threading
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import casadi as ca

from cranectl.collocation import NlpForm, PointFunctions
from cranectl.model import CraneModel

__all__ = [
    "CACHE_ENV",
    "CFLAGS",
    "NATIVE",
    "RESIDUAL_OPTIONS",
    "STATE_ONLY",
    "BuildRecord",
    "CompileError",
    "Recipe",
    "build_library",
    "builds",
    "cache_dir",
    "compile_functions",
    "compiled_model",
    "compiled_point_functions",
    "ode_jacobian",
    "residual_jacobian",
    "with_ode_jacobian",
]

CACHE_ENV = "CRANECTL_CACHE_DIR"
CC_ENV = "CC"
CFLAGS = ("-shared", "-fPIC")
# The host's vector units (AVX, FMA): RK4 of the reference case runs twice as fast (measured). The cache key holds
# the CPU's identity, so a cache shared between machines never loads another CPU's code; a compiler that rejects
# the flag gets the portable build.
NATIVE = ("-march=native",)
# gcc -O2 pays on the small ODE and RK4 libraries; on the Jacobians and Hessians (1-4 million characters of C)
# it takes ten times as long as -O1 for about 10 % (measured), so those with over 500k characters get -O1.


def _optimisation(source: str) -> tuple[str, ...]:
    return ("-O2" if len(source) < 500_000 else "-O1", *CFLAGS)


# The source of the code that turns a Recipe's inputs into C, read once at import so that the keys stay the same
# for the life of a process
_RULE_SOURCE = inspect.getsource(_optimisation)


def _digest(identity: Sequence[str]) -> str:
    return hashlib.sha256("\0".join(identity).encode()).hexdigest()[:20]


def _cpu_identity() -> str:
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return f"{platform.machine()} {platform.processor()}"
    lines = [line for line in text.splitlines() if line.startswith(("model name", "flags", "Features"))]
    return f"{platform.machine()} " + " ".join(sorted(set(lines)))


class CompileError(RuntimeError):
    """Code generation, the C compiler or loading the library failed."""


@dataclass(frozen=True)
class BuildRecord:
    """One library: where it is and what it cost.

    Attributes
    ----------
    name : library name
    path : the shared library
    cached : True if it was loaded from the cache without compiling
    codegen_s, compile_s, load_s : wall times of code generation, the C compiler and loading, s
    """

    name: str
    path: Path
    cached: bool
    codegen_s: float
    compile_s: float
    load_s: float


@dataclass(frozen=True)
class Recipe:
    """Functions formed only when their library is not cached yet.

    Attributes
    ----------
    names : names of the Functions, in the order `make` returns them
    key : a text that determines them completely (e.g. the serialised Function they are derived from and the
        source of the code that derives them); it replaces the generated C in the cache key
    make : forms the Functions
    """

    names: tuple[str, ...]
    key: str
    make: Callable[[], Sequence[ca.Function]]


_BUILDS: list[BuildRecord] = []
_WARNED: set[str] = set()


def builds() -> tuple[BuildRecord, ...]:
    """Libraries built or loaded in this process, oldest first."""
    return tuple(_BUILDS)


def cache_dir() -> Path:
    """Directory of the compiled libraries (created if missing)."""
    override = os.environ.get(CACHE_ENV)
    if override:
        path = Path(override)
    else:
        base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
        path = Path(base) / "cranectl"
    path.mkdir(parents=True, exist_ok=True)
    return path


def _compiler() -> str | None:
    return shutil.which(os.environ.get(CC_ENV, "gcc")) or shutil.which("cc")


def build_library(name: str, functions: Sequence[ca.Function] | Recipe, directory: Path | None = None) -> BuildRecord:
    """Generate C for `functions` into one shared library, or find it in the cache.

    Parameters
    ----------
    name : str
        Readable part of the file name.
    functions : sequence of ca.Function, or Recipe
        Code-generatable Functions (SX, or MX of code-generatable nodes); an External loaded from the library
        finds ``jac_<f>`` etc. among them by name. A Recipe's Functions are formed only if not cached.
    directory : Path, optional
        Cache directory (default `cache_dir()`).

    Raises
    ------
    CompileError
    """
    compiler = _compiler()
    if compiler is None:
        raise CompileError("no C compiler found (set $CC or install gcc)")
    folder = directory if directory is not None else cache_dir()
    folder.mkdir(parents=True, exist_ok=True)
    machine = [*NATIVE, _cpu_identity(), ca.__version__]
    lib: Path | None = None
    if isinstance(functions, Recipe):
        # the flags follow from the source, which follows from the recipe: the rule that picks them is in the key
        lib = folder / f"{name}-{_digest([functions.key, compiler, _RULE_SOURCE, *CFLAGS, *machine])}.so"
        if lib.exists():
            return BuildRecord(name, lib, True, 0.0, 0.0, 0.0)
        functions = functions.make()
    t0 = time.perf_counter()
    try:
        gen = ca.CodeGenerator(f"{name}.c", {"with_header": False})
        for fn in functions:
            gen.add(fn)
        source = gen.dump()
    except RuntimeError as err:
        raise CompileError(f"code generation of {name} failed: {err}") from err
    codegen_s = time.perf_counter() - t0
    flags = _optimisation(source)
    if lib is None:
        lib = folder / f"{name}-{_digest([source, compiler, *flags, *machine])}.so"
    compile_s, cached = 0.0, lib.exists()
    if not cached:
        t1 = time.perf_counter()
        # a private temporary name, renamed into place: concurrent processes never load a half-written library
        with tempfile.TemporaryDirectory(dir=folder) as tmp:
            src, out = Path(tmp) / f"{name}.c", Path(tmp) / f"{name}.so"
            src.write_text(source)
            for extra in (NATIVE, ()):
                command = [compiler, *flags, *extra, str(src), "-o", str(out), "-lm"]
                proc = subprocess.run(command, capture_output=True, text=True, check=False)
                if proc.returncode == 0:
                    break
            if proc.returncode != 0:
                raise CompileError(f"{compiler} failed on {name}: {proc.stderr.strip()[-500:]}")
            os.replace(out, lib)
        compile_s = time.perf_counter() - t1
    record = BuildRecord(name, lib, cached, codegen_s, compile_s, 0.0)
    return record


def compile_functions(
    name: str,
    functions: Sequence[ca.Function] | Recipe,
    directory: Path | None = None,
    options: Mapping[str, Mapping[str, Any]] | None = None,
) -> tuple[list[ca.Function], BuildRecord | None]:
    """The Functions loaded from their compiled library, or themselves (with one warning) if that fails.

    Parameters
    ----------
    name : str
        Library name.
    functions : sequence of ca.Function, or Recipe
        The Functions to compile (a Recipe's are formed only if its library is not cached); the returned list
        is in the same order (same names and signatures).
    directory : Path, optional
        Cache directory.
    options : mapping, optional
        Options of the loaded External, by Function name (e.g. `STATE_ONLY`).

    Returns
    -------
    functions : list of ca.Function
    record : BuildRecord or None
        None when the VM Functions were returned.
    """
    names = functions.names if isinstance(functions, Recipe) else tuple(fn.name() for fn in functions)
    try:
        record = build_library(name, functions, directory)
        t0 = time.perf_counter()
        extra = options or {}
        loaded = [ca.external(fn, str(record.path), dict(extra.get(fn, {}))) for fn in names]
        record = replace(record, load_s=time.perf_counter() - t0)
    except (CompileError, RuntimeError, OSError) as err:
        kind = type(err).__name__
        if kind not in _WARNED:
            _WARNED.add(kind)
            warnings.warn(f"cranectl: running in the CasADi VM, compiling failed: {err}", RuntimeWarning, stacklevel=2)
        return list(functions.make() if isinstance(functions, Recipe) else functions), None
    _BUILDS.append(record)
    return loaded, record


# The integrators need d xdot / dx only; declaring u and p non-differentiable ('#u', '#p' in the signature)
# spares the 6 + n_p Jacobian columns of u and p, two thirds of the Jacobian's cost for the reference crane.
STATE_ONLY = {"is_diff_in": [True, False, False]}


def ode_jacobian(model: CraneModel) -> tuple[ca.Function, ca.Function]:
    """The model's ODE and its exact state Jacobian in the layout CasADi's External expects (``jac_crane_ode``).

    With w'' = A^-1 F and v = w'' held fixed, d w''/dx = A^-1 d(F - A v)/dx for x = (q, q'): one SX Jacobian of
    the 16-vector F - A v and a solve with 2n columns, instead of CasADi differentiating through the LDL^T solve
    (dA/dq is a 16 x 16 x 16 array). The ODE is for integrators: call it with the options `STATE_ONLY`, so that
    u and p are not differentiable (their Jacobian blocks are structurally empty).

    Returns
    -------
    ode : (x, u, p) -> xdot, named ``crane_ode``
    jac : (x, u, p, out_xdot) -> (d xdot/dx, [], []), named ``jac_crane_ode``
    """
    n, n_u, n_p = model.coords.n, model.n_inputs, model.params.size
    q, qd = ca.SX.sym("q", n), ca.SX.sym("qd", n)
    u, p, v = ca.SX.sym("u", n_u), ca.SX.sym("p", n_p), ca.SX.sym("v", n)
    a_sx, f_sx = model.dynamics(q, qd, u, p)
    residual_jac = ca.jacobian(f_sx - a_sx @ v, ca.vertcat(q, qd))
    diag, upper, order = ca.ldl(a_sx, True)
    lower = ca.ldl_solve(residual_jac, diag, upper, order)
    x, xdot = ca.vertcat(q, qd), ca.vertcat(ca.SX.sym("qd_out", n), v)
    jac = ca.Function(
        "jac_crane_ode",
        [x, u, p, xdot],
        [ca.vertcat(ca.horzcat(ca.SX(n, n), ca.SX.eye(n)), lower), ca.SX(2 * n, n_u), ca.SX(2 * n, n_p)],
        ["x", "u", "p", "out_xdot"],
        ["jac_xdot_x", "jac_xdot_u", "jac_xdot_p"],
    )
    return model.ode, jac


def compiled_model(
    model: CraneModel, jacobian: bool = False, directory: Path | None = None
) -> tuple[CraneModel, BuildRecord | None]:
    """A copy of `model` whose ``ode`` and ``outputs`` are compiled C (with the ODE's exact state Jacobian if
    `jacobian`), or `model` itself.

    The copy's ode is an External: it can be called and (with `jacobian`) differentiated once, but not
    code-generated into another library.
    """
    structure = model.structure
    label = f"crane_ode{'_jac' if jacobian else ''}_f{structure.n_feet}_y{structure.modes_y}_z{structure.modes_z}"
    options = {"crane_ode": STATE_ONLY} if jacobian else None
    names = ("crane_ode", model.outputs.name(), "jac_crane_ode")[: 3 if jacobian else 2]
    # the Jacobian and the C follow from the two Functions and `ode_jacobian`: a cached library skips forming them
    key = "\0".join([model.ode.serialize(), model.outputs.serialize(), _DERIVATION_SOURCE["ode"]])
    recipe = Recipe(names, key, lambda: [model.ode, model.outputs, ode_jacobian(model)[1]][: len(names)])
    funcs, record = compile_functions(label, recipe, directory, options)
    if record is None:
        return (with_ode_jacobian(model) if jacobian else model), None
    return replace(model, ode=funcs[0], outputs=funcs[1]), record


def with_ode_jacobian(model: CraneModel) -> CraneModel:
    """A copy of `model` whose VM ``ode`` is differentiated by `ode_jacobian`, like the compiled one.

    CVODES then takes the same Newton iterates in the VM as with the compiled library, so both agree to
    rounding; CasADi's own AD through the LDL^T solve gives a Jacobian equal only to rounding, which moves
    CVODES' step sequence and the results at the level of its tolerances.
    """
    ode, jac = ode_jacobian(model)
    x, u, p = ode.mx_in()
    custom = ca.Function(
        "crane_ode",
        [x, u, p],
        [ode(x, u, p)],
        ["x", "u", "p"],
        ["xdot"],
        {"custom_jacobian": jac, "jac_penalty": 0, **STATE_ONLY},
    )
    return replace(model, ode=custom)


def residual_jacobian(point: PointFunctions) -> ca.Function:
    """The residual's Jacobian in the layout CasADi's External expects (``jac_colloc_residual``), with P not
    differentiable (call the residual with `RESIDUAL_OPTIONS`).

    CasADi differentiates the NLP's constraints once, for the multipliers it reports; through a compiled
    residual it needs this Function. It calls ``colloc_jacobian``, so a library with both holds that code once.
    """
    z, par = point.residual.mx_in()
    r = ca.MX.sym("out_r", point.residual.sparsity_out(0))
    return ca.Function(
        "jac_colloc_residual",
        [z, par, r],
        [point.jacobian(z, par), ca.MX(r.numel(), par.numel())],
        ["z", "P", "out_r"],
        ["jac_r_z", "jac_r_P"],
    )


# The point parameters P are data of the NLP, never differentiated (as `residual_jacobian` assumes)
RESIDUAL_OPTIONS = {"is_diff_in": [True, False]}


def compiled_point_functions(
    model: CraneModel, directory: Path | None = None, form: NlpForm | None = None
) -> PointFunctions:
    """The collocation NLP's per-point residual, Jacobian and Hessian as compiled C (or the VM ones if that fails).

    The residual and its Jacobian (6k and 57k SX instructions for the full crane) share one library, the
    Hessian's upper triangle (148k) has its own; the two are built side by side by two compiler processes and
    cached like the model's, so only the first optimisation of a structure pays for gcc. The compiled residual
    took the reduced NLP's constraint evaluations from 3.5 to 0.35 ms (measured).
    """
    form = form or NlpForm()
    residual = PointFunctions.residual_of(model, form)
    s = model.structure
    drives = "".join(d[0] for d in form.drives) + ("_t" if form.free_time else "")
    label = f"colloc_f{s.n_feet}_y{s.modes_y}_z{s.modes_z}_{drives}"
    # Forming the derivatives (and their C, for a source key) took 0.3-0.5 s of every process's first NLP build;
    # they follow from the residual's expression graph and the code that differentiates it, which key them here.
    key = residual.serialize() + _DERIVATION_SOURCE["point"]
    point: list[PointFunctions] = []
    lock = threading.Lock()

    def derivative(index: int) -> list[ca.Function]:
        with lock:  # formed once, by whichever library is built first
            if not point:
                point.append(PointFunctions.of(model, form))
        pf = point[0]
        return [[pf.residual, residual_jacobian(pf), pf.jacobian], [pf.hessian]][index]

    libraries = (("colloc_residual", "jac_colloc_residual", "colloc_jacobian"), ("colloc_hessian",))
    recipes = [Recipe(names, "\0".join([*names, key]), lambda i=i: derivative(i)) for i, names in enumerate(libraries)]
    options = {"colloc_residual": RESIDUAL_OPTIONS}
    with ThreadPoolExecutor(max_workers=2) as pool:
        first = pool.submit(compile_functions, f"{label}_jac", recipes[0], directory, options)
        second = pool.submit(compile_functions, f"{label}_hess", recipes[1], directory)
        (residual, _, jacobian), _ = first.result()
        (hessian,), _ = second.result()
    return PointFunctions(residual=residual, jacobian=jacobian, hessian=hessian, form=form)


# The code that derives a Recipe's Functions, part of its key; read at import, like _RULE_SOURCE
_DERIVATION_SOURCE = {
    "ode": inspect.getsource(ode_jacobian),
    "point": inspect.getsource(PointFunctions) + inspect.getsource(residual_jacobian),
}
