"""The metric of a sweep: what each run's ``error`` is measured with.

A sweep file's ``metric`` names a validation case of :mod:`sphrun.validation`
or a function ``package.module:function`` (looked for beside the sweep file
and in the working folder when it is not importable as it is).
"""

from __future__ import annotations

import importlib
import math
import sys
from pathlib import Path
from typing import Callable

from ..errors import ConfigError, SphrunError
from .schema import Sweep


def resolve_metric(spec: str, search_path: list[str] = ()) -> Callable[[Path], dict]:
    """The metric named in a sweep file as a function run_dir -> {error, tolerance, passed, details}.

    ``NAME``: a case of :mod:`sphrun.validation` (``measure(NAME, run_dir)``);
    ``package.module:function``: a function ``(run_dir: Path) -> float``."""
    if ":" in spec:
        mod_name, fn_name = spec.split(":", 1)
        try:
            module = importlib.import_module(mod_name)
        except ModuleNotFoundError:
            for p in search_path:
                if p not in sys.path:
                    sys.path.append(p)
            try:
                module = importlib.import_module(mod_name)
            except ModuleNotFoundError as exc:
                raise SphrunError(f"cannot import {mod_name} ({exc})") from None
        fn = getattr(module, fn_name, None)
        if not callable(fn):
            raise SphrunError(f"{mod_name} has no function {fn_name}")

        def measure_fn(run_dir: Path) -> dict:
            return {"error": float(fn(Path(run_dir))), "tolerance": math.nan, "passed": None, "details": {}}

        return measure_fn
    try:
        from .. import validation
    except ImportError as exc:
        raise SphrunError(f"{spec}: the validation cases (sphrun.validation) cannot be imported ({exc}); "
                          'use "package.module:function" or drop the metric') from None
    if spec not in validation.CASES:
        raise SphrunError(f"unknown validation case {spec!r} (valid: {', '.join(sorted(validation.CASES))}; "
                          'or "package.module:function")')

    def measure_case(run_dir: Path) -> dict:
        m = validation.measure(spec, Path(run_dir))
        return {"error": float(m.error), "tolerance": float(m.tolerance), "passed": bool(m.passed),
                "details": dict(m.details)}

    return measure_case


def check_metric(sweep: Sweep) -> None:
    """Fail before anything runs if the sweep's metric cannot be resolved here."""
    if sweep.metric:
        try:
            resolve_metric(sweep.metric, sweep.search_path)
        except SphrunError as exc:
            raise ConfigError(str(sweep.path), "metric", str(exc)) from None
