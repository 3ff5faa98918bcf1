"""``sphrun export``: a run's frames as plain files for tools that do not read H5MD or XDMF.

Formats (each into ``<run>/export/`` unless told otherwise):

* ``vtu``: one VTK XML unstructured grid per frame (``frame_0000.vtu``, ...; a
  vertex cell per particle, binary base64 data with UInt64 headers) and
  ``frames.pvd``, the collection ParaView and pyvista open as a time series;
* ``vtkhdf``: one ``trajectory.vtkhdf`` (VTKHDF 2.0, an UnstructuredGrid with a
  ``Steps`` group: every frame in one file, the vertex cells stored once);
  VTK >= 9.3 and ParaView >= 5.12 read it;
* ``csv``: one ``frame_0000.csv`` per frame (id, species, t, position,
  velocity, scalar fields) and ``probe_<name>.csv`` per probe (t and value).

Every format writes ``walls.vtp`` too where the scene has finite walls (the
funnel, the pivot, polygon walls): VTK polydata of the wall polygons (3D) or
segments (2D), so the container shows beside the particles.  Position and
velocity are padded to three components (zeros) in 1D and 2D, as in the XDMF
sidecar; ``species`` is 0 for fluid, 1 for boundary particles.
"""

from __future__ import annotations

import base64
import csv
from pathlib import Path
from typing import Iterator
from xml.sax.saxutils import quoteattr

import h5py
import numpy as np

from . import h5layout as H
from .errors import SphrunError
from .integrity import check_layout, open_for_reading, reading, text
from .safe_yaml import parse as parse_yaml

FORMATS = ("vtu", "vtkhdf", "csv")


class _Run:
    """A run's trajectory, read one frame at a time."""

    def __init__(self, run: Path):
        path = run / "trajectory.h5" if run.is_dir() else run
        if not path.is_file():
            raise SphrunError(f"{run}: no trajectory.h5 here")
        self.path = path
        with reading(path, "export"), open_for_reading(path) as f:
            check_layout(f)
            self.dim = int(f[H.BOX].attrs[H.BOX_DIMENSION])
            self.n = int(f[H.MASS].shape[0])
            self.time = f[H.field(H.POSITION)][H.TIME][...]
            self.fields = sorted(n for n in f[H.FLUID] if n not in H.NOT_FIELDS)
            fluid = int(f[H.PARAMETERS].attrs.get(H.FLUID_PARTICLES, self.n))
            self.config = text(f[H.CONFIG][()], H.CONFIG)
        self.species = (np.arange(self.n) >= fluid).astype(np.int32)

    def frames(self) -> Iterator[tuple[int, float, dict[str, np.ndarray]]]:
        """(index, time, {field: values}) per frame; position and velocity as [N][3]."""
        with reading(self.path, "export"), open_for_reading(self.path) as f:
            for k, t in enumerate(self.time):
                data = {}
                for name in self.fields:
                    v = f[H.field(name)][H.VALUE][k]
                    if v.ndim == 2:
                        v = np.hstack([v, np.zeros((v.shape[0], 3 - v.shape[1]))])
                    data[name] = v
                yield k, float(t), data


# ------------------------------------------------------------------ VTK XML
def _b64(a: np.ndarray) -> str:
    """VTK XML ``format="binary"`` data: base64 of a UInt64 byte count then the bytes."""
    raw = np.ascontiguousarray(a).tobytes()
    return base64.b64encode(np.uint64(len(raw)).tobytes() + raw).decode("ascii")


_VTK_TYPES = {np.dtype(np.float64): "Float64", np.dtype(np.int64): "Int64", np.dtype(np.int32): "Int32",
              np.dtype(np.uint8): "UInt8"}


def _array(name: str, a: np.ndarray) -> str:
    comps = a.shape[1] if a.ndim == 2 else 1
    return (f'<DataArray type="{_VTK_TYPES[a.dtype]}" Name={quoteattr(name)} NumberOfComponents="{comps}" '
            f'format="binary">{_b64(a)}</DataArray>')


def _vtu(data: dict[str, np.ndarray], species: np.ndarray, t: float) -> str:
    n = species.shape[0]
    pts = data[H.POSITION]
    arrays = [_array(name, v) for name, v in data.items() if name != H.POSITION]
    arrays.append(_array("species", species))
    return "\n".join([
        '<?xml version="1.0"?>',
        '<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian" header_type="UInt64">',
        "<UnstructuredGrid>",
        f'<FieldData><DataArray type="Float64" Name="TimeValue" NumberOfTuples="1" format="binary">'
        f"{_b64(np.array([t]))}</DataArray></FieldData>",
        f'<Piece NumberOfPoints="{n}" NumberOfCells="{n}">',
        "<PointData>", *arrays, "</PointData>",
        "<Points>", _array("Points", pts), "</Points>",
        "<Cells>", _array("connectivity", np.arange(n, dtype=np.int64)),
        _array("offsets", np.arange(1, n + 1, dtype=np.int64)),
        _array("types", np.full(n, 1, np.uint8)),  # VTK_VERTEX
        "</Cells>", "</Piece>", "</UnstructuredGrid>", "</VTKFile>", ""])


def _write_vtu(run: _Run, out: Path) -> list[Path]:
    files = []
    entries = []
    for k, t, data in run.frames():
        name = f"frame_{k:04d}.vtu"
        (out / name).write_text(_vtu(data, run.species, t))
        files.append(out / name)
        entries.append(f'<DataSet timestep="{t:.17g}" part="0" file="{name}"/>')
    pvd = out / "frames.pvd"
    pvd.write_text("\n".join(['<?xml version="1.0"?>', '<VTKFile type="Collection" version="1.0">',
                              "<Collection>", *entries, "</Collection>", "</VTKFile>", ""]))
    return [pvd, *files]


# ------------------------------------------------------------------ VTKHDF
def _write_vtkhdf(run: _Run, out: Path) -> list[Path]:
    """VTKHDF 2.0 UnstructuredGrid with Steps: points and point data appended per
    frame, one set of N vertex cells shared by every frame (cell offsets 0)."""
    path = out / "trajectory.vtkhdf"
    n, nf = run.n, len(run.time)
    with h5py.File(path, "w") as f:
        root = f.create_group("VTKHDF")
        root.attrs["Version"] = np.array([2, 0], dtype=np.int64)
        kind = "UnstructuredGrid".encode("ascii")
        root.attrs.create("Type", kind, dtype=h5py.string_dtype("ascii", len(kind)))
        root["NumberOfPoints"] = np.full(nf, n, np.int64)
        root["NumberOfCells"] = np.array([n], np.int64)
        root["NumberOfConnectivityIds"] = np.array([n], np.int64)
        root["Types"] = np.full(n, 1, np.uint8)  # VTK_VERTEX
        root["Connectivity"] = np.arange(n, dtype=np.int64)
        root["Offsets"] = np.arange(n + 1, dtype=np.int64)
        points = root.create_dataset("Points", (nf * n, 3), dtype=np.float64)
        pd = root.create_group("PointData")
        arrays = {}
        steps = root.create_group("Steps")
        steps.attrs["NSteps"] = np.int64(nf)
        steps["Values"] = run.time.astype(np.float64)
        steps["PartOffsets"] = np.zeros(nf, np.int64)
        steps["NumberOfParts"] = np.ones(nf, np.int64)
        steps["PointOffsets"] = np.arange(nf, dtype=np.int64) * n
        steps["CellOffsets"] = np.zeros((nf, 1), np.int64)
        steps["ConnectivityIdOffsets"] = np.zeros((nf, 1), np.int64)
        pdo = steps.create_group("PointDataOffsets")
        for k, _, data in run.frames():
            points[k * n:(k + 1) * n] = data[H.POSITION]
            for name, v in data.items():
                if name == H.POSITION:
                    continue
                if name not in arrays:
                    arrays[name] = pd.create_dataset(name, (nf * n, *v.shape[1:]), dtype=np.float64)
                    pdo[name] = np.arange(nf, dtype=np.int64) * n
                arrays[name][k * n:(k + 1) * n] = v
        pd["species"] = run.species
        pdo["species"] = np.zeros(nf, np.int64)  # one copy, every frame
    return [path]


# ------------------------------------------------------------------ CSV
def _write_csv(run: _Run, out: Path) -> list[Path]:
    files = []
    axes = "xyz"[: run.dim]
    for k, t, data in run.frames():
        scalars = [f for f in data if f not in (H.POSITION, "velocity")]
        cols = ["id", "species", "t", *axes, *(f"v{a}" for a in axes), *scalars]
        table = np.column_stack([np.full(run.n, t), data[H.POSITION][:, : run.dim],
                                 data["velocity"][:, : run.dim], *(data[f] for f in scalars)])
        path = out / f"frame_{k:04d}.csv"
        with open(path, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(cols)
            for i, row in enumerate(table):
                w.writerow([i, int(run.species[i]), *(repr(float(x)) for x in row)])
        files.append(path)
    from .probes import read_probes

    for name, (t, v) in read_probes(run.path).items():
        path = out / f"probe_{name}.csv"
        v = v if v.ndim == 2 else v[:, None]
        with open(path, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["t"] + ([f"v{'xyz'[c]}" for c in range(v.shape[1])] if v.shape[1] > 1 else [name]))
            for tk, row in zip(t, v):
                w.writerow([repr(float(tk))] + [repr(float(x)) for x in row])
        files.append(path)
    return files


# ------------------------------------------------------------------ walls
def walls_vtp(run: _Run, path: Path) -> Path | None:
    """The scene's finite walls as VTK polydata (polygons in 3D, lines in 2D); None without any."""
    from .boundaries import build_walls
    from .config import parse_config

    with reading(run.path, "export"):
        scene = parse_yaml(run.config)
    walls = build_walls(parse_config(scene, str(run.path)), str(run.path))
    polys = walls.polygons(pad3=True)
    if not polys:
        return None
    pts = np.vstack(polys)
    conn = np.arange(pts.shape[0], dtype=np.int64)
    offsets = np.cumsum([p.shape[0] for p in polys]).astype(np.int64)
    kind = "Polys" if run.dim == 3 else "Lines"
    counts = {"Polys": len(polys) if kind == "Polys" else 0, "Lines": len(polys) if kind == "Lines" else 0}
    path.write_text("\n".join([
        '<?xml version="1.0"?>',
        '<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian" header_type="UInt64">', "<PolyData>",
        f'<Piece NumberOfPoints="{pts.shape[0]}" NumberOfVerts="0" NumberOfLines="{counts["Lines"]}" '
        f'NumberOfStrips="0" NumberOfPolys="{counts["Polys"]}">',
        "<Points>", _array("Points", pts), "</Points>",
        f"<{kind}>", _array("connectivity", conn), _array("offsets", offsets), f"</{kind}>",
        "</Piece>", "</PolyData>", "</VTKFile>", ""]))
    return path


def export(run: Path, fmt: str, out: Path | None = None) -> list[Path]:
    """Write run ``run``'s frames in format ``fmt`` into ``out`` (default ``<run>/export``)."""
    if fmt not in FORMATS:
        raise SphrunError(f"--format {fmt}: unknown format (valid: {', '.join(FORMATS)})")
    r = _Run(Path(run))
    out = Path(out) if out is not None else r.path.parent / "export"
    try:
        out.mkdir(parents=True, exist_ok=True)
        files = {"vtu": _write_vtu, "vtkhdf": _write_vtkhdf, "csv": _write_csv}[fmt](r, out)
        w = walls_vtp(r, out / "walls.vtp")
    except OSError as exc:
        raise SphrunError(f"{out}: cannot write the export ({exc.strerror or exc})") from None
    return files + ([w] if w else [])
