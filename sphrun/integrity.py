"""Is a trajectory file whole?  One line naming the file and what is wrong, never a traceback.

A trajectory can be damaged in many ways: flipped bytes on disk, a file cut
short by a full disk or a copy, a group or attribute removed or rewritten by
hand.  HDF5 itself notices some of them (a bad signature, a truncated file, a
metadata checksum) and h5py raises ``OSError`` or ``KeyError``; others leave
a file that opens but does not hold together (a mass array shorter than the frames, a dimension of 9, a
config that is not text).  Here:

* :func:`reading` turns whatever HDF5, h5py, numpy or decoding raise while a
  file is read into :class:`DamagedTrajectory`, an :class:`OutputError` (exit 2);
* :func:`check_layout` checks that the parts :mod:`sphrun.h5layout` names are
  there and agree in shape (what ``info``, ``report``, ``export`` and
  ``sphrun.load`` read);
* :func:`state_digest` is the CRC-32 of a checkpoint's arrays and scalars,
  stored with it and compared before a resume trusts it, so that a changed,
  NaN-filled or reshaped engine state is refused rather than carried on.

The frames carry no checksum of their own (HDF5's Fletcher-32 filter was tried):
HDF5 rewrites a chunk of several frames, or of 4096 observable rows, each time
one is added, and a kill in the middle of that write leaves a chunk whose
checksum no longer matches, so that the frames before the checkpoint become
unreadable and the run is lost (tests/test_resume.py, kills at random moments).
Without a checksum such a chunk still holds the committed frames as they were,
and resume overwrites the rest; bytes flipped on disk inside frame data read as
wrong numbers, as in any HDF5 file without filters.
"""

from __future__ import annotations

import os
import time
import zlib
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterator

import h5py
import numpy as np

from . import h5layout as H
from . import layout as L
from .errors import OutputError

#: what h5py, numpy and decoding raise on a damaged file
DAMAGE = (OSError, KeyError, ValueError, IndexError, TypeError, AttributeError, UnicodeError, RuntimeError,
          OverflowError, StopIteration)


class DamagedTrajectory(OutputError):
    """A trajectory file that is not whole; names the file and what is wrong
    (``why``: the error found, where there was one)."""

    def __init__(self, message: str, why: str = ""):
        super().__init__(message)
        self.why = why


def why_damaged(exc: BaseException) -> str:
    """What a damaged file raised, in one short line (the exception's type and message)."""
    msg = str(exc.args[0]) if isinstance(exc, KeyError) and exc.args else str(exc)
    msg = msg.replace("Unable to synchronously open ", "").replace("Unable to synchronously ", "")
    return f"{type(exc).__name__}: {msg}"[:300]


@contextmanager
def reading(path: str | Path, doing: str = "read") -> Iterator[None]:
    """Within: a damaged file becomes one :class:`DamagedTrajectory` line naming ``path``."""
    try:
        yield
    except DamagedTrajectory:
        raise
    except DAMAGE as exc:
        why = why_damaged(exc)
        raise DamagedTrajectory(f"{path}: cannot {doing}: the file is damaged or not a sphrun trajectory ({why})",
                                why) from None


def open_for_reading(path: str | Path, tries: int = 40, wait: float = 0.05) -> h5py.File:
    """``h5py.File(path, "r")`` without HDF5's file lock, for a file a run may be
    writing.  HDF5 records a new end of file before the data that fills it is out,
    so a reader can catch a running run's file looking cut short ("truncated
    file"); where the file changes while it waits, the open is tried again (up to
    ``tries`` times, ``wait`` s apart).  A file that does not change is damaged:
    the error is raised at once.  A file this process already holds open with
    HDF5's lock is opened as that handle is (HDF5 refuses mixed lock flags)."""
    path = Path(path)
    for attempt in range(tries):
        try:
            return h5py.File(path, "r", locking=False)
        except OSError as exc:
            if "locking flag" in str(exc):  # this process holds the file open with HDF5's lock
                return h5py.File(path, "r")  # (HDF5 shares one handle per file): open it as that one is
            before = os.stat(path)  # (a file that went away: that OSError)
            time.sleep(wait)
            after = os.stat(path)
            if attempt == tries - 1 or (before.st_size, before.st_mtime_ns) == (after.st_size, after.st_mtime_ns):
                raise
    raise AssertionError("unreachable")  # the loop returns or raises


def text(value: Any, what: str) -> str:
    """A string attribute or dataset as ``str`` (UTF-8), else ValueError naming ``what``."""
    if isinstance(value, (bytes, np.bytes_)):
        return bytes(value).decode("utf-8")
    if isinstance(value, str):
        return value
    raise ValueError(f"{what} is not text ({type(value).__name__})")


def _fail(what: str) -> None:
    raise ValueError(what)


def check_layout(f: h5py.File, every_observable: bool = False) -> None:
    """ValueError (or KeyError) naming the first part of an open trajectory that is
    missing or does not agree with the rest: creator, box dimension, mass, every
    field's frames and time, the observables, the config and terms.  With
    ``every_observable`` (to resume), each observable this sphrun writes must be
    there; a reader takes what a file of an older sphrun has."""
    creator = f[H.CREATOR].attrs.get(H.NAME)
    if creator is None or text(creator, "h5md/creator name") != "sphrun":
        _fail(f"its H5MD creator is {creator!r}, not sphrun")
    dim = f[H.BOX].attrs[H.BOX_DIMENSION]
    if np.ndim(dim) != 0 or int(dim) not in (1, 2, 3):
        _fail(f"{H.BOX} dimension is {dim!r}, not 1, 2 or 3")
    dim = int(dim)
    mass = f[H.MASS]
    if mass.ndim != 1 or mass.shape[0] < 1:
        _fail(f"{H.MASS} has shape {mass.shape}, not [N]")
    n = mass.shape[0]
    pos = f[H.field(H.POSITION)]
    step, time = pos[H.STEP], pos[H.TIME]
    if step.ndim != 1 or time.ndim != 1:
        _fail(f"{H.field(H.POSITION)} step or time is not one value per frame")
    for name in [m for m in f[H.FLUID] if m not in H.NOT_FIELDS]:
        value = f[H.field(name)][H.VALUE]
        shape = (n, dim) if name in (H.POSITION, "velocity") else (n,)
        if value.shape[1:] != shape:
            _fail(f"{H.field(name)}/value has frames of shape {value.shape[1:]}, not {shape} "
                  f"({n} particles in {dim}D)")
    edges = f[H.EDGES][H.VALUE]
    if edges.shape[1:] != (dim,):
        _fail(f"{H.EDGES}/value has shape {edges.shape}, not [frames][{dim}]")
    origin = np.asarray(f[H.BOX].attrs.get(H.BOX_ORIGIN, np.zeros(dim)))  # older files: none
    if origin.shape != (dim,):
        _fail(f"{H.BOX} sphrun_origin has shape {origin.shape}, not [{dim}]")
    obs = f[H.OBSERVABLES]
    missing = [name for name in [*L.OBS_NAMES.values(), H.MOMENTUM] if name != "time" and name not in obs]
    if missing and (every_observable or len(missing) == len(L.OBS_NAMES)):
        _fail(f"{H.OBSERVABLES} lacks {', '.join(missing)}")
    for name, g in obs.items():
        want = (dim,) if name == H.MOMENTUM else ()
        if g[H.VALUE].shape[1:] != want:
            _fail(f"{H.observable(name)}/value has rows of shape {g[H.VALUE].shape[1:]}, not {want}")
    config = text(f[H.CONFIG][()], H.CONFIG)
    if not config.strip():
        _fail(f"{H.CONFIG} is empty")
    terms = f[H.TERMS]
    if terms.ndim != 1:
        _fail(f"{H.TERMS} is not a list")
    for t in terms[...]:
        text(t, H.TERMS)
    text(f[H.PARAMETERS].attrs.get(H.STATUS, b"unknown"), "the status")


def state_digest(arrays: dict[str, np.ndarray], attrs: dict[str, Any]) -> int:
    """CRC-32 over a checkpoint: each array's name, dtype, shape and bytes (in name
    order), then each scalar attribute's name and value (``repr`` of the Python
    value, so 1 and 1.0 differ).  zlib's CRC-32 runs at a few GB/s: a 10^6-particle
    2D state (~100 MB) costs ~30 ms per checkpoint."""
    crc = 0
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        crc = zlib.crc32(f"{name}|{a.dtype.str}|{a.shape}|".encode(), crc)
        crc = zlib.crc32(memoryview(a).cast("B"), crc)
    for name in sorted(attrs):
        v = attrs[name]
        v = v.item() if isinstance(v, np.generic) else v
        crc = zlib.crc32(f"{name}={v!r};".encode(), crc)
    return crc
