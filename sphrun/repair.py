"""A trajectory whose XDMF links a kill cut short, rebuilt from its data.

Without SWMR (which lets a writer add no object and no attribute, and a run
adds both), HDF5 writes the metadata of a flush in no fixed order.  A SIGKILL
in the middle of a flush can then leave a group that points at a block that
never reached the disk ("addr overflow") or a heap whose free list is half
written ("free block size is zero?").  The metadata that grows at every frame
is the XDMF links' (:func:`sphrun.xdmf.link_frame`: a new group of virtual
datasets per frame, so the ``/xdmf`` group's symbol table, local heap and
global heap change in every frame's flush).  Killed at one of the last few
writes of a frame's flush, the file was left unreadable there.  Measured by
fault injection at random HDF5 writes of a run, ``strace -e
inject=pwrite64:signal=SIGKILL:when=K``: 8 kills in 80 left such a file; with
the rebuild all 80 resume bit for bit.

Those links hold no data: they map each frame's rows of the H5MD time series.
:func:`rebuild` copies every other object into a new file and makes the links
again, and the caller runs the resume's checks on the copy (the layout, every
object opened, the checkpoint's CRC-32) before it replaces the original.
Damage anywhere else stays damage: the copy fails, or the checks do.
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path

import h5py

from . import atomic as A
from . import h5layout as H
from .io import _field_names, _static_arrays
from .xdmf import link_frame


def rebuild(path: Path) -> Path:
    """A copy of the trajectory at ``path`` in a new temporary file beside it
    (``.trajectory.h5.<hex>.tmp``, the name a killed run's temporary has), with
    every object but ``/xdmf`` copied as it is and the XDMF links made again for
    every frame; returns the copy's path.  The original is only read.  Raises
    what HDF5 raises where an object other than the links cannot be read.

    Each top-level group is copied in one H5Ocopy, which keeps the hard links
    inside it (every field's ``step`` and ``time`` are one dataset)."""
    fd, tmp = A.new_file(path.parent, f".{path.name}.", ".tmp")
    os.close(fd)
    try:
        with h5py.File(path, "r", locking=False) as src, \
                h5py.File(tmp, "w", libver=("earliest", "latest")) as dst:
            for key, value in src.attrs.items():
                dst.attrs[key] = value
            for name in src:
                if name != H.XDMF:
                    src.copy(src[name], dst, name=name)
            n = int(dst[H.MASS].shape[0])
            fluid = int(dst[H.PARAMETERS].attrs.get(H.FLUID_PARTICLES, n))
            _static_arrays(dst, n, fluid)
            fields = _field_names(dst)
            for k in range(dst[H.field(H.POSITION)][H.TIME].shape[0]):
                link_frame(dst, k, fields)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    return Path(tmp)
