"""The XDMF 3 sidecar of a trajectory (``trajectory.xdmf``), so ParaView, VisIt, meshio and pyvista open a run directly.

ParaView's default XDMF reader (Xdmf3ReaderS, 5.11) crashes on, or reads no
points from, hyperslab data items, and meshio reads none; both read whole
datasets.  So each frame has HDF5 virtual datasets (``/xdmf/frame_<k>/<field>``,
:func:`link_frame`) that map to that frame's rows of the H5MD time series: no
data is stored twice, and every reader linked against HDF5 >= 1.10 resolves
them.  Position and velocity map to ``[N][3]`` whatever the dimension, the
missing components reading as the virtual dataset's fill value 0, so the
geometry is always XYZ and the velocity one vector.  The topology is one
polyvertex per particle (``/xdmf/vertices``: 0 .. N-1), the ``species`` array
(0 fluid, 1 boundary) an attribute on every frame.  :func:`write_xdmf`
replaces the file atomically, so a reader never sees half of it.
"""

from __future__ import annotations

from pathlib import Path
from xml.sax.saxutils import escape

import h5py
import numpy as np

from . import h5layout as H
from .atomic import replace_text


def frame_group(k: int) -> str:
    """The group of frame ``k``'s virtual datasets."""
    return f"{H.XDMF}/frame_{k}"


def link_frame(f: h5py.File, k: int, fields: list[str]) -> None:
    """Virtual datasets for frame ``k`` of every field: ``[N][3]`` for position and
    velocity (zeros past the scene's dimension), ``[N]`` for the rest.  An earlier
    group of that frame (a resumed run writes the frame again) is replaced."""
    g = frame_group(k)
    if g in f:
        del f[g]
    for name in fields:
        src = f[H.field(name)][H.VALUE]
        vs = h5py.VirtualSource(".", src.name, shape=src.shape, maxshape=src.maxshape)
        if src.ndim == 3:
            layout = h5py.VirtualLayout(shape=(src.shape[1], 3), dtype=src.dtype)
            layout[:, : src.shape[2]] = vs[k]
        else:
            layout = h5py.VirtualLayout(shape=(src.shape[1],), dtype=src.dtype)
            layout[:] = vs[k]
        f.create_virtual_dataset(f"{g}/{name}", layout, fillvalue=0.0)


def drop_frames_from(f: h5py.File, first: int) -> None:
    """Remove the virtual datasets of frames ``first`` and later (a resume cut them)."""
    if H.XDMF not in f:
        return
    for name in list(f[H.XDMF]):
        if name.startswith("frame_") and int(name[6:]) >= first:
            del f[H.XDMF][name]


def _item(h5name: str, path: str, dims: str, number: str = "Float", precision: int = 8) -> str:
    return (f'<DataItem Dimensions="{dims}" NumberType="{number}" Precision="{precision}" Format="HDF">'
            f"{escape(h5name)}:{path}</DataItem>")


def xdmf_text(h5name: str, n: int, times: np.ndarray, fields: list[str]) -> str:
    """The sidecar for ``len(times)`` frames of ``n`` particles stored in file
    ``h5name`` (its frames linked by :func:`link_frame`)."""
    topo = (f'<Topology TopologyType="Polyvertex" NumberOfElements="{n}" NodesPerElement="1">'
            + _item(h5name, f"/{H.XDMF_VERTICES}", f"{n}", "Int") + "</Topology>")
    species = ('<Attribute Name="species" AttributeType="Scalar" Center="Node">'
               + _item(h5name, f"/{H.SPECIES}", f"{n}", "Int", 4) + "</Attribute>")
    out = ['<?xml version="1.0" ?>', '<Xdmf Version="3.0">', "<Domain>",
           '<Grid Name="sphrun" GridType="Collection" CollectionType="Temporal">']
    for k, t in enumerate(times):
        g = frame_group(k)
        out.append(f'<Grid Name="frame_{k}" GridType="Uniform">')
        out.append(f'<Time Value="{float(t):.17g}"/>')
        out.append(topo)
        out.append('<Geometry GeometryType="XYZ">' + _item(h5name, f"/{g}/{H.POSITION}", f"{n} 3") + "</Geometry>")
        for name in fields:
            if name == H.POSITION:
                continue
            if name == "velocity":
                out.append('<Attribute Name="velocity" AttributeType="Vector" Center="Node">'
                           + _item(h5name, f"/{g}/{name}", f"{n} 3") + "</Attribute>")
            else:
                out.append(f'<Attribute Name="{name}" AttributeType="Scalar" Center="Node">'
                           + _item(h5name, f"/{g}/{name}", f"{n}") + "</Attribute>")
        out.append(species)
        out.append("</Grid>")
    out += ["</Grid>", "</Domain>", "</Xdmf>", ""]
    return "\n".join(out)


def write_xdmf(path: Path, h5name: str, n: int, times: np.ndarray, fields: list[str]) -> None:
    """(Re)write the sidecar at ``path`` atomically: a new temporary file of a
    unique name (created exclusively, so never a user's file or a link), then a
    rename over ``path``."""
    replace_text(path, xdmf_text(h5name, n, times, fields))
