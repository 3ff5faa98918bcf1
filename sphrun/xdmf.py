"""The XDMF 3 sidecar of a trajectory (``trajectory.xmf``), so ParaView and VisIt open a run directly.

The sidecar is a temporal collection of polyvertex grids, one per frame, whose
data items are hyperslabs of the HDF5 datasets (paths: :mod:`sphrun.h5layout`):
the geometry from the positions (1D: x from the file, y = z = 0 inline),
velocity as a vector in 3D or one scalar per component in 1D and 2D, every
other field as a scalar.  :func:`write_xdmf` replaces the file atomically, so a
reader never sees half of it.
"""

from __future__ import annotations

import contextlib
import os
import secrets
from pathlib import Path
from typing import Optional
from xml.sax.saxutils import escape

import numpy as np

from . import h5layout as H


def _slab(h5name: str, path: str, frame: int, nframes: int, n: int, comps: int, col: Optional[int] = None) -> str:
    """An XDMF hyperslab DataItem selecting one frame (and optionally one column)."""
    if comps == 0:  # scalar per particle: dataset [frames][n]
        sel = f"{frame} 0 1 1 1 {n}"
        dims_sel, dims_all, dims_out = "3 2", f"{nframes} {n}", f"{n}"
    elif col is None:
        sel = f"{frame} 0 0 1 1 1 1 {n} {comps}"
        dims_sel, dims_all, dims_out = "3 3", f"{nframes} {n} {comps}", f"{n} {comps}"
    else:
        sel = f"{frame} 0 {col} 1 1 1 1 {n} 1"
        dims_sel, dims_all, dims_out = "3 3", f"{nframes} {n} {comps}", f"{n}"
    return (
        f'<DataItem ItemType="HyperSlab" Dimensions="{dims_out}" Type="HyperSlab">'
        f'<DataItem Dimensions="{dims_sel}" Format="XML">{sel}</DataItem>'
        f'<DataItem Dimensions="{dims_all}" NumberType="Float" Precision="8" Format="HDF">'
        f"{escape(h5name)}:{path}</DataItem></DataItem>"
    )


def _value_path(name: str) -> str:
    """The absolute HDF5 path of a field's values, as XDMF names it."""
    return f"/{H.field(name)}/{H.VALUE}"


def xdmf_text(h5name: str, dim: int, n: int, times: np.ndarray, fields: list[str]) -> str:
    """The sidecar for ``len(times)`` frames of ``n`` particles in ``dim`` dimensions, stored in file ``h5name``."""
    nf = len(times)
    pos = _value_path(H.POSITION)
    out = ['<?xml version="1.0" ?>', '<Xdmf Version="3.0">', "<Domain>",
           '<Grid Name="sphrun" GridType="Collection" CollectionType="Temporal">']
    for k, t in enumerate(times):
        out.append(f'<Grid Name="frame_{k}" GridType="Uniform">')
        out.append(f'<Time Value="{float(t):.17g}"/>')
        out.append(f'<Topology TopologyType="Polyvertex" NumberOfElements="{n}" NodesPerElement="1"/>')
        if dim == 3:
            out.append('<Geometry GeometryType="XYZ">' + _slab(h5name, pos, k, nf, n, 3) + "</Geometry>")
        elif dim == 2:
            out.append('<Geometry GeometryType="XY">' + _slab(h5name, pos, k, nf, n, 2) + "</Geometry>")
        else:  # 1D: x from the file, y = z = 0
            out.append('<Geometry GeometryType="X_Y_Z">' + _slab(h5name, pos, k, nf, n, 1, 0)
                       + _zeros_item(n) + _zeros_item(n) + "</Geometry>")
        for name in fields:
            if name == H.POSITION:
                continue
            path = _value_path(name)
            if name == "velocity":
                if dim == 3:
                    out.append('<Attribute Name="velocity" AttributeType="Vector" Center="Node">'
                               + _slab(h5name, path, k, nf, n, 3) + "</Attribute>")
                else:
                    for c, ax in zip(range(dim), "xyz"):
                        out.append(f'<Attribute Name="velocity_{ax}" AttributeType="Scalar" Center="Node">'
                                   + _slab(h5name, path, k, nf, n, dim, c) + "</Attribute>")
            else:
                out.append(f'<Attribute Name="{name}" AttributeType="Scalar" Center="Node">'
                           + _slab(h5name, path, k, nf, n, 0) + "</Attribute>")
        out.append("</Grid>")
    out += ["</Grid>", "</Domain>", "</Xdmf>", ""]
    return "\n".join(out)


def _zeros_item(n: int) -> str:
    """n zeros inline (the missing y and z coordinates of a 1D scene)."""
    return f'<DataItem Dimensions="{n}" Format="XML">' + " ".join(["0"] * n) + "</DataItem>"


def _new_file(folder: Path, prefix: str, suffix: str) -> tuple[int, str]:
    """A new file of a random name in ``folder``, opened for writing; O_EXCL makes
    it fail rather than open an existing file or follow a link.  Mode 0666 less
    the umask, as a plain open would give (mkstemp gives 0600)."""
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0)
    for _ in range(100):
        name = os.path.join(folder, f"{prefix}{secrets.token_hex(6)}{suffix}")
        try:
            return os.open(name, flags, 0o666), name
        except FileExistsError:
            continue
    raise FileExistsError(f"{folder}: no free temporary name")


def write_xdmf(path: Path, h5name: str, dim: int, n: int, times: np.ndarray, fields: list[str]) -> None:
    """(Re)write the sidecar at ``path`` atomically: a new temporary file of a
    unique name (created exclusively, so never a user's file or a link), then a
    rename over ``path``."""
    path = Path(path)
    fd, tmp = _new_file(path.parent, f".{path.name}.", ".tmp")
    try:
        with os.fdopen(fd, "w") as f:
            f.write(xdmf_text(h5name, dim, n, times, fields))
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
