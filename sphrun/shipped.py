"""The configs shipped inside the package (``sphrun/configs/``, package data):
the funnel drop test, the paper's scenes (``paper/``), the validation cases
(``validation/``) and the sweeps (``sweeps/``).

They are found with :mod:`importlib.resources`, so an installed sphrun finds
them from any folder; in a source checkout ``configs/`` is a link to the same
folder.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path


def package_configs() -> Path:
    """The folder of configs installed with the package."""
    return Path(str(resources.files("sphrun") / "configs"))


def configs_dir() -> Path:
    """configs/ of the working folder if it holds the paper's scenes, else the package's."""
    here = Path.cwd() / "configs"
    if (here / "paper").is_dir():
        return here
    return package_configs()


def shipped_configs(folder: str) -> dict[str, Path]:
    """The YAML files of one folder of the package's configs (``paper``,
    ``validation``, ``sweeps``, or ``""`` for the top level), by name."""
    return {p.stem: p for p in sorted((package_configs() / folder).glob("*.yaml"))}


#: The validation cases' configs, ``<case>.yaml``.
VALIDATION_DIR = package_configs() / "validation"
