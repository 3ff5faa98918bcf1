"""Lattice blocks: the close-packed arrangements, hexagonal (triangular) in 2D and
face-centred cubic in 3D, isotropic to a higher order than the square one, tile
a periodic box and fill an open one."""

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


@pytest.mark.parametrize("dim, arrangement, words", [
    (3, "hexagonal", "hexagonal is a 2D arrangement; this scene is 3D"),
    (2, "fcc", "fcc is a 3D arrangement; this scene is 2D"),
    (1, "hexagonal", "hexagonal is a 2D arrangement; this scene is 1D")])
def test_a_close_packed_arrangement_of_another_dimension_is_refused(dim, arrangement, words):
    data = scene(dim, particles__blocks__0__arrangement=arrangement)
    with pytest.raises(ConfigError, match=r"particles\.blocks\.0\.arrangement: " + words):
        cfg_of(data)


def test_fcc_lattice_has_twelve_equal_neighbours_across_a_periodic_box():
    """A 1 m periodic cube at spacing 0.1: 6 cells a side of 4 particles, each with
    twelve nearest neighbours at a/sqrt(2) (a the cell side, 1/6 m), across the
    periodic faces too, the next shell at a; the volume per particle is the cube's
    over the count (here 16 % above spacing^3: whole cells), and the mass is
    the density times the cube's volume exactly."""
    data = scene(3, particles__spacing=0.1, domain={"lo": [0.0] * 3, "hi": [1.0] * 3, "periodic": [True] * 3},
                 particles__blocks=[{"kind": "lattice", "lo": [0.0] * 3, "hi": [1.0] * 3, "arrangement": "fcc",
                                     "density": 3.0}])
    ps = build_particles(cfg_of(data))
    x = ps.x
    assert len(x) == 4 * 6**3
    dd = x[:, None, :] - x[None, :, :]
    dd -= np.round(dd)
    dist = np.sqrt(np.sum(dd * dd, axis=-1)) + np.eye(len(x)) * 9.0
    near = np.sort(dist, axis=1)[:, :13]
    assert near[:, :12] == pytest.approx(np.full((len(x), 12), (1.0 / 6.0) / math.sqrt(2.0)), rel=1e-12)
    assert near[:, 12] == pytest.approx(np.full(len(x), 1.0 / 6.0), rel=1e-12)
    assert np.sum(ps.mass) == pytest.approx(3.0, rel=1e-12)
    assert np.all((x > 0.0) & (x < 1.0))
