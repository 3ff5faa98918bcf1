"""Building an engine variant: the body with the variant's switches, compiled and cached.

For a spec, :func:`engine_module` writes the module ``sphrun_engine_<key>.py``
into :func:`cache_dir`: the text of :mod:`sphrun.engine.body` with its marked
switch import (the line ending in :data:`MARK`) replaced by the variant's
constants (:meth:`EngineSpec.header`), and imports it.  numba treats module
globals as compile-time constants, so a disabled term is absent from the
machine code, not skipped by a branch per pair; ``cache=True`` keeps each
variant's machine code on disk, shared by every run with the same spec.

The neighbour list, the sort, and the kicks and drift with the walls
(:mod:`sphrun.engine.shared`) depend on the dimension and the periodic axes
alone: they go into a module of their own, ``sphrun_shared_<key>.py``,
generated the same way with those switches (:data:`GEOMETRY`), which the
variant imports in place of ``sphrun.engine.shared`` (the line ending in
:data:`GEOMETRY_IMPORT`).  Every variant of one geometry shares it and its
numba cache, so a new combination of terms does not compile them again.

A float32 variant (``run.precision: float32``) also computes in float32: numba
types a Python float literal, and the float64 Params, as float64, and one
float64 operand makes a whole expression float64 (a conversion per value and
half the SIMD lanes).  :func:`real32_source` rewrites the generated text, so
that every float literal in the compiled functions, and every ``prm.<field>``
they read, is cast to float32 (``_R(0.5)``, ``_R(prm.h)``).  This covers the
pair loops and their helpers (:mod:`~sphrun.engine.kernels`,
:mod:`~sphrun.engine.pairs`, :mod:`~sphrun.engine.eos`, and
:func:`~sphrun.engine.grid.nearest_image` with the geometry module's
``_separation``, from float32 copies generated beside the variant).  The time
step, the predictor, the kicks and drift, the observables' sums and the grad-h
Newton iteration keep float64 arithmetic (:data:`FLOAT64_BODY`).

numba's cache does not notice changes in the functions a compiled function
calls, so the key hashes the variant's header and every file of the
:mod:`sphrun.engine` package: any edit to what numba compiles (or to the code
that builds it) gives new module names, and an edit anywhere else none.
"""

from __future__ import annotations

import ast
import hashlib
import importlib.util
import io
import os
import sys
import tempfile
import tokenize
from importlib import resources
from pathlib import Path
from types import ModuleType
from typing import Optional

from .terms import variant

#: the end of the body's switch import, replaced by the variant's constants
MARK = "# noqa: F401,F403  sphrun: variant switches"
#: the end of the geometry module's switch import (sphrun/engine/shared.py), replaced by its constants
GEOMETRY_MARK = "# noqa: F401  sphrun: geometry switches"
#: the end of the body's import line from the geometry module, which a variant takes from its own
GEOMETRY_IMPORT = "# sphrun: geometry module"
#: the switches the geometry module reads
GEOMETRY = ("DIM", "PERIODIC_X", "PERIODIC_Y", "PERIODIC_Z")

#: the engine modules whose compiled functions a float32 variant takes from float32 copies
#: (None: every compiled function of the module; else only these)
REAL32_MODULES = {"kernels": None, "pairs": None, "eos": None, "grid": ("nearest_image",)}
#: the body's functions that keep float64 arithmetic in a float32 variant: time
#: and the time step, the predictor and the Cullen & Dehnen update (steps of dt),
#: the observables' sums (totals over every particle), the orchestrators, and
#: the grad-h Newton iteration (its tolerance, 1e-6 of h, is near float32's resolution)
FLOAT64_BODY = ("_predict", "_grad_h_density", "_cullen_dehnen", "_evaluate", "_reduce_blocks", "observe",
                "next_dt", "evaluate", "observed", "normals", "limits")
#: the geometry module's functions a float32 variant computes in float32 (the pair separation)
REAL32_GEOMETRY = ("_separation", "_position")
#: Params fields that are counts, not reals: never cast
INTEGRAL_PARAMS = ("n_fluid",)
#: the line a float32 module gains after its imports
REAL32_IMPORT = "from numpy import float32 as _R  # sphrun: float32 variant"

_loaded: dict = {}
_sources: dict[str, str] = {}
_geometries: dict[tuple[str, str], ModuleType] = {}
_needs: dict[str, list[tuple[str, str, str]]] = {}


class CacheRefused(Exception):
    """The engine cache folder is not one only this user can write: loading code from it is refused
    (sphrun.simulation turns it into a one-line SphrunError; the engine imports nothing else of sphrun)."""


def unsafe_reason(path: Path) -> str:
    """Why a cache folder could hold someone else's code ('' where it cannot): not a
    real folder (a link), owned by another user, writable by all, or writable by a
    group other than the user's own.  Compiled code from such a folder (a numba
    cache file is a pickle; a ``.pyc`` beside a module is run as it stands) would run
    as this user."""
    st = os.lstat(path)
    import stat as _stat

    if not _stat.S_ISDIR(st.st_mode):
        return "is not a folder (a link?)"
    if st.st_uid != os.getuid():
        return f"is owned by uid {st.st_uid}, not by this user ({os.getuid()})"
    if st.st_mode & 0o002:
        return "is writable by every user"
    if st.st_mode & 0o020 and st.st_gid != os.getgid():
        return f"is writable by group {st.st_gid}"
    return ""


def _private_folder(path: Path) -> Path:
    """``path`` created 0700 if missing; CacheRefused naming it where it, or numba's
    __pycache__ in it, is not safe (:func:`unsafe_reason`)."""
    path.mkdir(mode=0o700, parents=True, exist_ok=True)
    for p in (path, path / "__pycache__"):
        if p.exists() or p.is_symlink():
            why = unsafe_reason(p)
            if why:
                raise CacheRefused(f"engine cache {p} {why}: sphrun does not load compiled code from it "
                                   "(set SPHRUN_CACHE_DIR to a folder of your own)")
    return path


def cache_dir() -> Path:
    """Where generated engine modules (and their numba cache) live: SPHRUN_CACHE_DIR,
    else $XDG_CACHE_HOME/sphrun or ~/.cache/sphrun, its ``engines`` folder made
    0700.  A folder someone else could write is refused (CacheRefused); where the
    folder cannot be written at all, a new private temporary folder of this
    process serves instead (engines compile afresh there), never a shared one."""
    env = os.environ.get("SPHRUN_CACHE_DIR")
    base = Path(env) if env else Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "sphrun"
    path = base / "engines"
    try:
        _private_folder(path)
        probe = path / f".write-test-{os.getpid()}"
        probe.touch()
        probe.unlink()
        return path
    except OSError:
        pass
    global _fallback
    if _fallback is None:
        _fallback = Path(tempfile.mkdtemp(prefix="sphrun-engines-"))  # unique and 0700: never shared
    return _fallback


_fallback = None


def package_digest() -> str:
    """SHA-256 of every Python file of the engine package, in name order."""
    h = hashlib.sha256()
    pkg = resources.files("sphrun.engine")
    for entry in sorted(pkg.iterdir(), key=lambda e: e.name):
        if entry.name.endswith(".py"):
            h.update(entry.name.encode())
            h.update(entry.read_bytes())
    return h.hexdigest()


def _marked_line(text: str, mark: str, where: str) -> tuple[list[str], int]:
    """The lines of ``text`` and the index of its one line ending in ``mark``."""
    lines = text.split("\n")
    marked = [k for k, line in enumerate(lines) if line.endswith(mark)]
    if len(marked) != 1:
        raise RuntimeError(f"{where}: expected one line ending in {mark!r}, found {len(marked)}")
    return lines, marked[0]


def geometry_source(spec, real32: Optional[dict] = None) -> str:
    """The generated geometry module's text for a spec: sphrun/engine/shared.py with
    its switches (:data:`GEOMETRY`) set; for a float32 variant, its pair separation
    in float32 (:data:`REAL32_GEOMETRY`), importing the float32 copies ``real32``
    (engine module -> generated name)."""
    text = resources.files("sphrun.engine").joinpath("shared.py").read_text()
    lines, k = _marked_line(text, GEOMETRY_MARK, "sphrun/engine/shared.py")
    consts = variant(spec).constants()
    header = ["# sphrun engine geometry " + ", ".join(f"{n}={consts[n]!r}" for n in GEOMETRY),
              "# generated file: do not edit"] + [f"{n} = {consts[n]!r}" for n in GEOMETRY]
    source = "\n".join(lines[:k] + header + lines[k + 1:])
    if spec.float32:
        source = real32_source(source, only=REAL32_GEOMETRY, modules=real32)
    return source


def variant_source(spec, geometry: str = "sphrun.engine.shared", real32: Optional[dict] = None) -> str:
    """The generated module's text for a spec: the body with its switches set, and
    its geometry part (sphrun.engine.shared) taken from the module ``geometry``;
    for a float32 variant, rewritten by :func:`real32_source` (but for
    :data:`FLOAT64_BODY`), importing the float32 copies ``real32`` (engine module ->
    generated name; default: the engine modules themselves)."""
    body = resources.files("sphrun.engine").joinpath("body.py").read_text()
    lines, g = _marked_line(body, GEOMETRY_IMPORT, "sphrun/engine/body.py")
    lines[g] = lines[g].replace("from sphrun.engine.shared import", f"from {geometry} import", 1)
    _, k = _marked_line(body, MARK, "sphrun/engine/body.py")
    source = "\n".join(lines[:k]) + "\n" + variant(spec).header() + "\n".join(lines[k + 1:])
    if spec.float32:
        source = real32_source(source, exempt=FLOAT64_BODY, modules=real32)
    return source


def real32_modules() -> list[tuple[str, str, str]]:
    """(name, path, source) of the float32 copies of :data:`REAL32_MODULES`, generated."""
    out = []
    for mod, only in REAL32_MODULES.items():
        text = resources.files("sphrun.engine").joinpath(f"{mod}.py").read_text()
        source = real32_source(text, only=only)
        name, path = _generated(f"sphrun_real32_{mod}", source)
        out.append((name, path, source))
    return out


def _is_float_literal(text: str) -> bool:
    """Whether a NUMBER token is a float (``0.5``, ``1e-6``, ``2.``), not an integer or complex."""
    t = text.lower()
    return not t.startswith("0x") and not t.endswith("j") and ("." in t or "e" in t)


def real32_source(text: str, only=None, exempt=(), modules=None) -> str:
    """``text`` (an engine module) for a float32 variant: in each top-level function
    decorated with ``njit`` or ``internal`` (those named in ``only``, if given, and not in
    ``exempt``) every float literal becomes ``_R(literal)`` and every read of a
    Params field ``prm.<name>`` becomes ``_R(prm.<name>)`` (counts excepted,
    :data:`INTEGRAL_PARAMS`), with ``_R`` numpy's float32, imported after the
    module's imports.  ``modules`` maps engine modules (``sphrun.engine.pairs``) to
    the generated float32 copies the text imports instead.  Tokens are rewritten,
    not text, so strings, comments and names are left as they are."""
    tree = ast.parse(text)
    spans = []
    for node in tree.body:
        if not isinstance(node, ast.FunctionDef) or (only is not None and node.name not in only):
            continue
        if node.name in exempt:
            continue
        decorated = any(ast.unparse(d).startswith(("njit", "internal")) for d in node.decorator_list)
        if decorated:
            spans.append((node.lineno, node.end_lineno))
    inside = lambda row: any(a <= row <= b for a, b in spans)  # noqa: E731
    edits = []  # (start, end, new text), positions as (row, col)
    toks = list(tokenize.generate_tokens(io.StringIO(text).readline))
    for k, tok in enumerate(toks):
        if not inside(tok.start[0]):
            continue
        if tok.type == tokenize.NUMBER and _is_float_literal(tok.string):
            edits.append((tok.start, tok.end, f"_R({tok.string})"))
        elif (tok.type == tokenize.NAME and tok.string == "prm" and k + 2 < len(toks)
              and toks[k + 1].string == "." and toks[k + 2].type == tokenize.NAME
              and toks[k + 2].string not in INTEGRAL_PARAMS and (k == 0 or toks[k - 1].string != ".")):
            edits.append((tok.start, toks[k + 2].end, f"_R(prm.{toks[k + 2].string})"))
    lines = text.split("\n")
    for (r0, c0), (r1, c1), new in sorted(edits, reverse=True):
        assert r0 == r1, "a rewritten token spans lines"
        line = lines[r0 - 1]
        lines[r0 - 1] = line[:c0] + new + line[c1:]
    for old, new in (modules or {}).items():
        lines = [line.replace(f"from {old} import", f"from {new} import") if line.startswith("from ") else line
                 for line in lines]
    last = max(n.end_lineno for n in tree.body if isinstance(n, (ast.Import, ast.ImportFrom)))
    return "\n".join(lines[:last] + [REAL32_IMPORT] + lines[last:])


def _generated(prefix: str, source: str) -> tuple[str, str]:
    """Name and path of the generated module ``<prefix>_<key>`` of ``source`` in the
    cache folder, written there (atomically: concurrent runs, sweeps, may
    generate the same module) unless it already holds that text."""
    digest = hashlib.sha256((package_digest() + source).encode()).hexdigest()[:16]
    name = f"{prefix}_{digest}"
    path = cache_dir() / f"{name}.py"
    if not path.exists() or path.read_text() != source:
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
        with os.fdopen(fd, "w") as f:
            f.write(source)
        os.replace(tmp, path)
    return name, str(path)


def compiled_before(module: ModuleType, names=None) -> bool:
    """Whether numba's on-disk cache already holds machine code for the functions
    ``names`` of this generated module (default: what a run compiles,
    sphrun.engine.driver.ORDER but the warm functions, which are typed, never
    compiled), so that the first call loads rather than
    compiles: an index file for each, beside the module that defines it (the
    geometry module for advance).  A compile writes its kernels' indexes first
    and an entry's once the entry is done, so a compile under way elsewhere does
    not read as done.  Asked before that call; a stale index (another numba)
    still reads as cached, and then the first call recompiles."""
    from .driver import ORDER, WARMS

    for name in [n for n in ORDER if n not in WARMS] if names is None else names:
        fn = getattr(getattr(module, name, None), "py_func", None)
        if fn is None:
            return False
        path = Path(fn.__code__.co_filename)
        index = f"{path.stem}.{fn.__qualname__}-{fn.__code__.co_firstlineno}.py*.nbi"
        if not any((path.parent / "__pycache__").glob(index)):
            return False
    return True


def cache_holds(module: ModuleType, name: str, sig) -> bool:
    """Whether numba's on-disk cache holds machine code of ``module``'s function
    ``name`` for the signature ``sig``, fresh for its source (its index lists the
    key numba's first compile for ``sig`` looks up): that compile loads rather
    than compiles.  A stale or missing index, or a function numba does not
    cache, reads as not held."""
    fn = getattr(module, name, None)
    cache = getattr(fn, "_cache", None)
    if cache is None or not hasattr(cache, "_index_key"):
        return False
    try:
        key = cache._index_key(sig, fn.targetctx.codegen())
        return key in cache._cache_file._load_index()
    except Exception:   # an index another numba wrote
        return False


def engine_module(spec) -> ModuleType:
    """The compiled engine module for ``spec`` (generated once, cached on disk);
    specs that differ only in runtime switches share it."""
    key = variant(spec)
    mod = _loaded.get(key)
    if mod is not None:
        return mod
    before = real32_modules() if key.float32 else []
    for name, path, source in before:
        _load_shared(name, path, source)
    real32 = {f"sphrun.engine.{m}": name for m, (name, _, _) in zip(REAL32_MODULES, before)}
    gsource = geometry_source(key, real32)
    gname, gpath = _generated("sphrun_shared", gsource)
    _load_shared(gname, gpath, gsource)
    source = variant_source(key, gname, real32)
    name, path = _generated("sphrun_engine", source)
    mod = load_module(name, path, source)
    _loaded[key] = mod
    _sources[name] = source
    _needs[name] = before + [(gname, gpath, gsource)]
    return mod


def _load_shared(name: str, path: str, source: str) -> ModuleType:
    """A generated module that variants import (geometry, float32 copies), loaded once
    per process and registered as the one they import (a test may have loaded
    another cache folder's)."""
    mod = _geometries.get((name, path))
    if mod is None:
        mod = _geometries[(name, path)] = load_module(name, path, source)
    sys.modules[name] = mod
    return mod


def source_of(module: ModuleType) -> str:
    """The text an engine module of :func:`engine_module` was run from."""
    return _sources[module.__name__]


def needs(module: ModuleType) -> list[tuple[str, str, str]]:
    """(name, path, source) of the generated modules ``module`` imports (its
    float32 copies and its geometry module), in the order to load them; none for a module built elsewhere."""
    return list(_needs.get(module.__name__, ()))


def load_module(name: str, path: str, source: str) -> ModuleType:
    """The generated module ``name`` run from ``source`` (the text sphrun generated
    and compared, compiled here in ~30 ms), registered in sys.modules: never from
    a .pyc beside it, which the import system would trust on its recorded mtime
    and size alone.  numba finds its cache from the code's file name (path)."""
    spec_ = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec_)
    sys.modules[name] = mod
    exec(compile(source, path, "exec"), mod.__dict__)  # noqa: S102 - sphrun's own generated source
    return mod
