"""The paper's experiments (section V, figures 2-5) as a manifest of configs.

``sphrun reproduce paper`` runs each config of :data:`PAPER_RUNS` into
``results/paper/<name>`` and writes the reports and an index.  ``end_scale``
shortens every run (for CI) by scaling its end time.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Callable, Optional

from . import config as C
from .shipped import configs_dir

# (config path relative to configs/, what it reproduces)
PAPER_RUNS = [
    ("paper/stability_10.yaml", "section V-B: smallest stability run, 10 particles, no external force"),
    ("paper/stability_100.yaml", "figure 2: 100 particles, no external force"),
    ("paper/gravity_drop.yaml", "figure 3: 10 particles under gravity"),
    ("paper/funnel_steady.yaml", "figure 4 (a, b): funnel container, steady state"),
    ("funnel.yaml", "figure 4 (c, d): funnel drop test under gravity"),
    ("paper/stability_500.yaml", "figure 5 (a): 500 particles"),
    ("paper/stability_1000.yaml", "figure 5 (b): 1000 particles"),
    ("paper/funnel_upward.yaml", "figure 5 (c): upward funnel"),
    ("paper/funnel_pivot.yaml", "figure 5 (d): funnel with a pivot at the bottom"),
]
STABILITY_RUNS = ("stability_10", "stability_100", "stability_500", "stability_1000")


def paper_configs(end_scale: float = 1.0, root: Optional[Path] = None) -> list[tuple[Path, C.SceneConfig, str]]:
    root = root or configs_dir()
    out = []
    for rel, what in PAPER_RUNS:
        path = root / rel
        cfg = C.load_config(path)
        if end_scale != 1.0:
            cfg = C.load_config(path, {"time.end": cfg.time.end * end_scale})
        out.append((path, cfg, what))
    return out


def reproduce(results: Path, end_scale: float = 1.0, overwrite: bool = False, animate: bool = False,
              on_run: Optional[Callable] = None):
    """Run every paper config, then report; returns (reports, wall time [s])."""
    from .report import report_run, write_index
    from .runner import run

    t0 = time.perf_counter()
    results = Path(results)
    results.mkdir(parents=True, exist_ok=True)
    reports = []
    for path, cfg, what in paper_configs(end_scale):
        res = run(cfg, results / cfg.name, overwrite=overwrite, source=str(path), config_path=path)
        if on_run is not None:
            on_run(cfg, what, res)
    for path, cfg, what in paper_configs(end_scale):
        rep = report_run(results / cfg.name, animate=animate)
        rep.metrics.description = f"{what}. {rep.metrics.description}"
        reports.append(rep)
    wall = time.perf_counter() - t0
    write_index(reports, results, title="Reproduction of the paper's experiments",
                extra_md=f"Configs in configs/; end-time scale {end_scale:g}; full reproduction wall time "
                         f"{wall:.1f} s.")
    return reports, wall
