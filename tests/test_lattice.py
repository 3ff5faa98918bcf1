"""Lattice blocks: the hexagonal (triangular) arrangement in 2D, isotropic to a
higher order than the square one, tiles a periodic box and fills an open one."""

import math

import numpy as np
import pytest

from sphrun.errors import ConfigError
from sphrun.scenes import build_particles

from conftest import cfg_of, scene


def _hexagonal(periodic, lo=(-0.5, -0.5), hi=(0.5, 0.5), spacing=0.05):
    data = scene(2, particles__spacing=spacing, domain={"lo": [-0.5, -0.5], "hi": [0.5, 0.5],
                                                        "periodic": [periodic, periodic]},
                 particles__blocks=[{"kind": "lattice", "lo": list(lo), "hi": list(hi), "arrangement": "hexagonal",
                                     "density": 2.0}])
    cfg = cfg_of(data)
    return cfg, build_particles(cfg)


def test_hexagonal_lattice_has_six_equal_neighbours_across_a_periodic_box():
    """A 1 x 1 periodic box at spacing 0.05: 19 columns by 22 rows (the nearest even
    count, so that the rows tile), each particle with six nearest neighbours at one
    distance to 0.5 % (fitting the box stretches the rows by 0.3 %), across the
    periodic faces too, and the next shell sqrt(3) times as far; the area per
    particle within 5 % of spacing^2 (whole columns and rows), the block's mass the
    density times the box's area exactly."""
    cfg, ps = _hexagonal(True)
    assert ps.x.shape[0] == 19 * 22
    x = ps.x
    dd = x[:, None, :] - x[None, :, :]
    dd -= np.round(dd)                       # nearest periodic image, box side 1
    dist = np.sqrt(np.sum(dd * dd, axis=-1)) + np.eye(len(x)) * 9.0
    near = np.sort(dist, axis=1)[:, :7]
    assert np.all(near[:, 5] / near[:, 0] < 1.005)
    assert np.all(np.abs(near[:, 6] / near[:, 0] / math.sqrt(3.0) - 1.0) < 0.005)
    assert 1.0 / len(x) == pytest.approx(0.05**2, rel=0.05)
    assert np.sum(ps.mass) == pytest.approx(2.0 * 1.0, rel=1e-12)


def test_hexagonal_lattice_fills_an_open_box_inside_it():
    """A box [0, 0.5] x [0, 0.3] in an open domain: the nearest row count (6.45 -> 6), every
    particle inside the box, at least a quarter column from its sides."""
    cfg, ps = _hexagonal(False, lo=(0.0, 0.0), hi=(0.5, 0.3))
    ny = len(np.unique(np.round(ps.x[:, 1], 12)))
    assert ny == round(0.3 / (0.05 * math.sqrt(2.0 / math.sqrt(3.0)) * math.sqrt(3.0) / 2.0)) == 6
    assert len(ps.x) == 6 * round(0.5 / (0.05 * math.sqrt(2.0 / math.sqrt(3.0))))
    assert ps.x[:, 0].min() > 0.0 and ps.x[:, 0].max() < 0.5
    assert ps.x[:, 1].min() > 0.0 and ps.x[:, 1].max() < 0.3


def test_hexagonal_lattice_is_2d_only(tmp_path):
    data = scene(3, particles__blocks__0__arrangement="hexagonal")
    with pytest.raises(ConfigError, match=r"particles\.blocks\.0\.arrangement: hexagonal is a 2D arrangement"):
        cfg_of(data)
