"""The XDMF 3 sidecar of a trajectory (``trajectory.xmf``), so ParaView and VisIt open a run directly.

The sidecar is a temporal collection of polyvertex grids, one per frame, whose
data items are hyperslabs of the HDF5 datasets (paths: :mod:`sphrun.h5layout`):
the geometry from the positions (1D: x from the file, y = z = 0 inline),
velocity as a vector in 3D or one scalar per component in 1D and 2D, every
other field as a scalar.  :func:`write_xdmf` replaces the file atomically, so a
reader never sees half of it.
"""

from __future__ import annotations

import os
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


def write_xdmf(path: Path, h5name: str, dim: int, n: int, times: np.ndarray, fields: list[str]) -> None:
    """(Re)write the sidecar at ``path`` atomically (a temporary file, then a rename)."""
    path = Path(path)
    tmp = path.with_suffix(".xmf.tmp")
    tmp.write_text(xdmf_text(h5name, dim, n, times, fields))
    os.replace(tmp, path)
