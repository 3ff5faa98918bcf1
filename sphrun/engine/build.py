"""Building an engine variant: the body with the variant's switches, compiled and cached.

For a spec, :func:`engine_module` writes the module ``sphrun_engine_<key>.py``
into :func:`cache_dir`: the text of :mod:`sphrun.engine.body` with its marked
switch import (the line ending in :data:`MARK`) replaced by the variant's
constants (:meth:`EngineSpec.header`), and imports it.  numba treats module
globals as compile-time constants, so a disabled term is absent from the
machine code, not skipped by a branch per pair; ``cache=True`` keeps each
variant's machine code on disk, shared by every run with the same spec.

numba's cache does not notice changes in the functions a compiled function
calls, so the key hashes the variant's header and every file of the
:mod:`sphrun.engine` package: any edit to what numba compiles (or to the code
that builds it) gives new module names, and an edit anywhere else none.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import sys
import tempfile
from importlib import resources
from pathlib import Path
from types import ModuleType

from .terms import variant

#: the end of the body's switch import, replaced by the variant's constants
MARK = "# noqa: F401,F403  sphrun: variant switches"

_loaded: dict = {}


def cache_dir() -> Path:
    """Where generated engine modules (and their numba cache) live."""
    env = os.environ.get("SPHRUN_CACHE_DIR")
    base = Path(env) if env else Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "sphrun"
    path = base / "engines"
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = path / ".write-test"
        probe.touch()
        probe.unlink()
    except OSError:
        path = Path(tempfile.gettempdir()) / f"sphrun-engines-{os.getuid()}"
        path.mkdir(parents=True, exist_ok=True)
    return path


def package_digest() -> str:
    """SHA-256 of every Python file of the engine package, in name order."""
    h = hashlib.sha256()
    pkg = resources.files("sphrun.engine")
    for entry in sorted(pkg.iterdir(), key=lambda e: e.name):
        if entry.name.endswith(".py"):
            h.update(entry.name.encode())
            h.update(entry.read_bytes())
    return h.hexdigest()


def variant_source(spec) -> str:
    """The generated module's text for a spec: the body with its switches set."""
    body = resources.files("sphrun.engine").joinpath("body.py").read_text()
    lines = body.split("\n")
    marked = [k for k, line in enumerate(lines) if line.endswith(MARK)]
    if len(marked) != 1:
        raise RuntimeError(f"sphrun/engine/body.py: expected one line ending in {MARK!r}, found {len(marked)}")
    k = marked[0]
    return "\n".join(lines[:k]) + "\n" + variant(spec).header() + "\n".join(lines[k + 1:])


def compiled_before(module: ModuleType) -> bool:
    """Whether numba's on-disk cache already holds machine code for this generated
    module (its index files beside it), so that the first call loads rather than
    compiles.  Asked before that call; a stale index (another numba) still reads
    as cached, and then the first call recompiles."""
    path = Path(module.__file__)
    return any((path.parent / "__pycache__").glob(f"{path.stem}.*.nbi"))


def engine_module(spec) -> ModuleType:
    """The compiled engine module for ``spec`` (generated once, cached on disk);
    specs that differ only in runtime switches share it."""
    key = variant(spec)
    mod = _loaded.get(key)
    if mod is not None:
        return mod
    source = variant_source(key)
    digest = hashlib.sha256((package_digest() + source).encode()).hexdigest()[:16]
    name = f"sphrun_engine_{digest}"
    path = cache_dir() / f"{name}.py"
    if not path.exists() or path.read_text() != source:
        # write atomically: concurrent runs (sweeps) may generate the same variant
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
        with os.fdopen(fd, "w") as f:
            f.write(source)
        os.replace(tmp, path)
    spec_ = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec_)
    sys.modules[name] = mod
    spec_.loader.exec_module(mod)
    _loaded[key] = mod
    return mod
