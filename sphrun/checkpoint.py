"""Checkpoints inside a trajectory file: two slots that alternate, one committed.

The engine state is stored exactly as the engine holds it (sorted by cell), so
a resumed run repeats the uninterrupted one bit for bit.  :func:`write` fills
the slot that is not the committed one and flushes; :func:`commit` names it
the valid one only after the slot and the frame that goes with it are flushed,
so a kill at any point leaves one consistent checkpoint.  Each slot also
records the file's extent (frames and observed steps) at its checkpoint, so
a resume can drop what was written after it, and the CRC-32 of its arrays and
scalars (:func:`sphrun.integrity.state_digest`), so a resume refuses a state
that changed on disk.  Paths: :mod:`sphrun.h5layout`.
"""

from __future__ import annotations

from typing import Any

import h5py
import numpy as np

from . import h5layout as H
from .integrity import state_digest


def write(f: h5py.File, arrays: dict[str, np.ndarray], attrs: dict[str, Any], *, frames: int,
          observed_steps: int) -> int:
    """Write a state into the spare slot and flush; returns the slot (commit it with :func:`commit`).

    ``frames`` and ``observed_steps``: the file's extent that goes with the state."""
    top = f.require_group(H.CHECKPOINT)
    slot = 1 - int(top.attrs.get(H.CHECKPOINT_CURRENT, 1))
    g = f.require_group(H.checkpoint_slot(slot))
    for name, arr in arrays.items():
        if name in g and g[name].shape == arr.shape and g[name].dtype == arr.dtype:
            g[name][...] = arr
        else:
            if name in g:
                del g[name]
            g.create_dataset(name, data=arr)
    for k, v in attrs.items():
        g.attrs[k] = v
    g.attrs[H.CHECKPOINT_FRAMES] = frames
    g.attrs[H.CHECKPOINT_OBSERVED] = observed_steps
    g.attrs[H.CHECKPOINT_DIGEST] = np.int64(state_digest(arrays, {k: v for k, v in g.attrs.items()
                                                                  if k != H.CHECKPOINT_DIGEST}))
    f.flush()
    return slot


def commit(f: h5py.File, slot: int) -> None:
    """Make ``slot`` the valid checkpoint and flush."""
    f[H.CHECKPOINT].attrs[H.CHECKPOINT_CURRENT] = slot
    f.flush()


def exists(f: h5py.File) -> bool:
    """Has the file any checkpoint group?"""
    return H.CHECKPOINT in f


def current(f: h5py.File) -> h5py.Group:
    """The committed slot; KeyError if none was committed."""
    top = f[H.CHECKPOINT]
    if H.CHECKPOINT_CURRENT not in top.attrs:
        raise KeyError("no complete checkpoint")
    slot = top.attrs[H.CHECKPOINT_CURRENT]
    if not isinstance(slot, (int, np.integer)) or int(slot) not in (0, 1):
        raise ValueError(f"{H.CHECKPOINT} current is {slot!r}, not slot 0 or 1")
    return f[H.checkpoint_slot(int(slot))]


def read(f: h5py.File) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """(arrays, attributes) of the committed checkpoint; ValueError where they do not
    match the CRC-32 written with them (a file written before sphrun kept one
    has none, and is read unchecked)."""
    ck = current(f)
    arrays, attrs = {k: ck[k][...] for k in ck}, dict(ck.attrs)
    stored = attrs.pop(H.CHECKPOINT_DIGEST, None)
    if stored is not None and int(stored) != state_digest(arrays, attrs):
        raise ValueError(f"the checkpoint ({ck.name}) does not match the checksum written with it")
    return arrays, attrs


def extent(f: h5py.File) -> tuple[int, int]:
    """(frames, observed steps) the file held at the committed checkpoint."""
    ck = current(f)
    return int(ck.attrs[H.CHECKPOINT_FRAMES]), int(ck.attrs[H.CHECKPOINT_OBSERVED])
