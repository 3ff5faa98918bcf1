"""Trajectory files: HDF5 in the H5MD 1.1 layout, with an XDMF 3 sidecar.

:class:`TrajectoryWriter` writes a run's ``trajectory.h5`` as it goes (and
reopens one to resume it); :func:`load` reads it back as a :class:`Trajectory`.
The file's layout (every group, dataset and attribute) is written down once,
in :mod:`sphrun.h5layout`; the double-slot checkpoints are :mod:`sphrun.checkpoint`
and the XDMF sidecar (``trajectory.xdmf``) is :mod:`sphrun.xdmf`.

Particles are written in their original id order.  Frames and observables are
appended and flushed as the run goes, so a crash or a kill keeps everything
written up to the last flush, and ``status`` says how the run ended
(``running``, ``completed``, ``unstable``, ``interrupted``, ``failed``).  A kill
in the middle of a flush can leave the XDMF links' metadata half written; a
resume rebuilds such a file from its data (:mod:`sphrun.repair`).
The XDMF sidecar is rewritten (atomically) after every frame, so ParaView and
VisIt open the run directly, also while it runs.  Observables and probe samples
(:mod:`sphrun.probes`, ``/probes/<name>``) are kept in memory as they come and
appended to the file before each frame, checkpoint and status write (and
whenever :data:`PENDING_ROWS` of them have gathered), so they are flushed with
the frames at the cost of one dataset resize per frame rather than per chunk of
steps; a resume drops those written after the checkpoint.
"""

from __future__ import annotations

import contextlib
import math
import os
import time
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any, Optional, Sequence

import h5py
import numpy as np

from . import atomic as A
from . import checkpoint
from . import h5layout as H
from . import layout as L
from . import probes as P
from .errors import OutputError
from .integrity import check_layout, open_for_reading, reading, text
from .h5layout import UNITS  # noqa: F401 - the units of the stored quantities, also read from here
from .xdmf import drop_frames_from, link_frame, write_xdmf, xdmf_text  # noqa: F401 - xdmf_text: also read from here

_STR = h5py.string_dtype()
#: HDF5's chunk cache per dataset of a writer, set explicitly: with h5py's default the resident
#: memory of a long run grew with the observables written (about 1 byte in memory per byte
#: written, benchmarks/output_memory.py); with an explicit 1 MiB it stays flat
CHUNK_CACHE = 1 << 20
#: the sidecar is rewritten at most this often while a run writes frames (and at close)
XDMF_SECONDS = 2.0
_clock = time.monotonic


def _ascii(text: str) -> np.bytes_:
    """A fixed-length ASCII string (H5MD's recommendation for the strings it defines)."""
    return np.bytes_(text.encode("ascii"))


def _ascii_array(items) -> np.ndarray:
    """An array of fixed-length ASCII strings."""
    items = [str(i).encode("ascii") for i in items]
    return np.array(items, dtype=f"S{max([len(i) for i in items] + [1])}")


def _static_arrays(f: h5py.File, n: int, fluid: int) -> None:
    """The time-independent arrays a reader wants beside the fields: ``species``
    (0 fluid, 1 boundary; H5MD's particle type element) and the XDMF sidecar's
    polyvertex list.  Written once (a resume finds them)."""
    if H.SPECIES not in f:
        f.create_dataset(H.SPECIES, data=(np.arange(n) >= fluid).astype(np.int32))
    if H.XDMF_VERTICES not in f:
        f.create_dataset(H.XDMF_VERTICES, data=np.arange(n, dtype=np.int64))

#: observable rows (or samples of one probe) kept in memory before they are written
PENDING_ROWS = 4096


def _append(ds: h5py.Dataset, value) -> None:
    n = ds.shape[0]
    ds.resize(n + 1, axis=0)
    ds[n] = value


def _series_clock(f: h5py.File) -> tuple[h5py.Dataset, h5py.Dataset]:
    """The (step, time) datasets every observable shares."""
    first = next(iter(f[H.OBSERVABLES].values()))
    return first[H.STEP], first[H.TIME]


def _field_names(f: h5py.File) -> list[str]:
    """The per-frame fields stored in the file, in name order."""
    return [n for n in f[H.FLUID] if n not in H.NOT_FIELDS]


class NoCheckpoint(OutputError):
    """A trajectory with no committed checkpoint: stopped before its first frame."""


def resumable(f: h5py.File, path: Path) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """The committed checkpoint of an open trajectory, once the file is found whole
    enough to continue: its layout (sphrun.integrity.check_layout), the checkpoint's
    checksum, its positions' shape and the frames it counts.  NoCheckpoint where
    the run stopped before its first frame; ValueError or KeyError where damaged."""
    if not (checkpoint.exists(f) and H.CHECKPOINT_CURRENT in f[H.CHECKPOINT].attrs):
        raise NoCheckpoint(f"{path}: cannot resume (no checkpoint: the run stopped before its first frame "
                           "was written; run it again with --overwrite)")
    check_layout(f, every_observable=True)
    f.visititems(lambda name, obj: None)  # open every object once: damaged metadata shows now, not mid-run
    arrays, attrs = checkpoint.read(f)
    x = arrays.get("x")
    n, dim = int(f[H.MASS].shape[0]), int(f[H.BOX].attrs[H.BOX_DIMENSION])
    if x is None or x.shape != (n, dim):
        raise ValueError(f"the checkpoint's positions have shape {None if x is None else x.shape}, not ({n}, {dim})")
    frames, _ = checkpoint.extent(f)
    held = f[H.field(H.POSITION)][H.TIME].shape[0]
    if not 1 <= frames <= held:
        raise ValueError(f"the checkpoint counts {frames} frames; the file holds {held}")
    return arrays, attrs


def _status_attrs(f: h5py.File, status: str, reason: str, step: int, time: float, particles) -> None:
    pa = f[H.PARAMETERS]
    pa.attrs[H.STATUS] = status
    pa.attrs[H.STATUS_REASON] = reason
    pa.attrs[H.STATUS_STEP] = np.int64(step)
    pa.attrs[H.STATUS_TIME] = float(time)
    pa.attrs[H.STATUS_PARTICLES] = np.asarray(particles if particles is not None else [], np.int64)


def write_status(path: Path, status: str, reason: str = "", step: int = -1, time: float = float("nan")) -> None:
    """Set the status of a closed trajectory (a run stopped after its file was made,
    before its writer was handed over: sphrun.runner)."""
    with h5py.File(path, "r+") as f:
        _status_attrs(f, status, reason, step, time, None)


class TrajectoryWriter:
    """Incremental H5MD writer for one run."""

    def __init__(self, path: Path, *, dim: int, mass: np.ndarray, domain_lo, domain_hi,
                 fields: list[str], config_text: str, terms: list[str], provenance: dict[str, Any],
                 creator_version: str, periodic=None):
        self.path = Path(path)
        self.dim = dim
        self.n = int(mass.shape[0])
        self.fields = list(fields)
        self.domain_lo = np.asarray(domain_lo, float)
        self.domain_hi = np.asarray(domain_hi, float)
        self.frames = 0
        # built under a temporary name and renamed into place once flushed: a kill while
        # HDF5 writes the first metadata leaves no half-made trajectory.h5, only a
        # temporary file the next run in the folder removes (stale_temporaries)
        fd, tmp = A.new_file(self.path.parent, f".{self.path.name}.", ".tmp")
        os.close(fd)
        self.f = None
        try:
            self.f = h5py.File(tmp, "w", libver=("earliest", "latest"), rdcc_nbytes=CHUNK_CACHE)
            self._create(dim, mass, fields, config_text, terms, provenance, creator_version, periodic)
            os.replace(tmp, self.path)
        except BaseException:  # (a signal may land after the rename: the file is then whole, closed here)
            if self.f is not None and self.f.id.valid:
                self.f.close()
            with contextlib.suppress(OSError):
                os.unlink(tmp)
            raise
        self.xmf_path = self.path.with_suffix(".xdmf")
        self._xdmf_at = -math.inf

    def _create(self, dim, mass, fields, config_text, terms, provenance, creator_version, periodic) -> None:
        f = self.f
        h5 = f.create_group(H.H5MD)
        h5.attrs[H.VERSION] = np.array([1, 1], dtype=np.int32)
        f.create_group(H.AUTHOR).attrs[H.NAME] = _ascii(str(provenance.get("user", "unknown"))
                                                        .encode("ascii", "replace").decode())
        cr = f.create_group(H.CREATOR)
        cr.attrs[H.NAME] = _ascii("sphrun")
        cr.attrs[H.VERSION] = _ascii(creator_version)
        units = f.create_group(H.UNITS_MODULE)
        units.attrs[H.VERSION] = np.array([1, 0], dtype=np.int32)
        units.attrs["system"] = _ascii("SI")
        f.create_group(H.FLUID)
        n, d = self.n, dim
        chunk_frames = max(1, min(64, (1 << 20) // max(1, n * d * 8)))
        pos = f.create_group(H.field(H.POSITION))
        self._step = pos.create_dataset(H.STEP, (0,), maxshape=(None,), dtype=np.int64, chunks=(256,))
        self._time = pos.create_dataset(H.TIME, (0,), maxshape=(None,), dtype=np.float64, chunks=(256,))
        self._time.attrs[H.UNIT] = _ascii(H.UNITS["time"])
        self._value: dict[str, h5py.Dataset] = {}
        for name in self.fields:
            g = pos if name == H.POSITION else f.create_group(H.field(name))
            if name != H.POSITION:
                g[H.STEP] = self._step  # hard links: all fields share the frames' step/time
                g[H.TIME] = self._time
            shape = (n, d) if name in ("position", "velocity") else (n,)
            ds = g.create_dataset(H.VALUE, (0, *shape), maxshape=(None, *shape), dtype=np.float64,
                                  chunks=(chunk_frames, *shape))
            ds.attrs[H.UNIT] = _ascii(H.UNITS.get(name, ""))
            self._value[name] = ds
        box = f.create_group(H.BOX)
        box.attrs[H.BOX_DIMENSION] = np.int32(d)
        periodic = list(periodic or [False] * d)
        box.attrs[H.BOX_BOUNDARY] = _ascii_array(["periodic" if p else "none" for p in periodic])
        edges = f.create_group(H.EDGES)
        edges[H.STEP] = self._step
        edges[H.TIME] = self._time
        self._edges = edges.create_dataset(H.VALUE, (0, d), maxshape=(None, d), dtype=np.float64)
        self._edges.attrs[H.UNIT] = _ascii(H.UNITS["position"])
        box.attrs[H.BOX_ORIGIN] = self.domain_lo
        ms = f.create_dataset(H.MASS, data=np.asarray(mass, float))
        ms.attrs[H.UNIT] = _ascii(H.UNITS["mass"])
        _static_arrays(f, n, int(provenance.get("fluid_particles", n)))
        # per-step observables
        f.create_group(H.OBSERVABLES)
        self._obs_step = None
        self._obs: dict[str, h5py.Dataset] = {}
        for col, name in L.OBS_NAMES.items():
            if name == "time":
                continue
            self._obs[name] = self._obs_group(name, ())
        self._obs[H.MOMENTUM] = self._obs_group(H.MOMENTUM, (d,))
        self._obs[H.DT_LIMIT].attrs[H.LIMIT_NAMES] = np.array(L.LIMIT_NAMES, dtype=_STR)
        # parameters and provenance
        pa = f.create_group(H.PARAMETERS)
        f.create_dataset(H.CONFIG, data=config_text, dtype=_STR)
        f.create_dataset(H.TERMS, data=np.array(terms, dtype=_STR))
        for k, v in provenance.items():
            pa.attrs[k] = v if v is not None else ""
        self._probes: dict[str, tuple] = {}
        self._pending: dict[str, tuple[list, list, list]] = {}
        self._pending_obs: list[tuple[int, np.ndarray]] = []
        self._pending_rows = 0
        self.set_status("running")
        self.f.flush()

    def _obs_group(self, name, shape):
        g = self.f.create_group(H.observable(name))
        if self._obs_step is None:
            self._obs_step = g.create_dataset(H.STEP, (0,), maxshape=(None,), dtype=np.int64, chunks=(4096,))
            self._obs_time = g.create_dataset(H.TIME, (0,), maxshape=(None,), dtype=np.float64, chunks=(4096,))
            self._obs_time.attrs[H.UNIT] = _ascii(H.UNITS["time"])
        else:
            g[H.STEP] = self._obs_step
            g[H.TIME] = self._obs_time
        dtype = np.int32 if name == H.DT_LIMIT else np.float64
        ds = g.create_dataset(H.VALUE, (0, *shape), maxshape=(None, *shape), dtype=dtype, chunks=(4096, *shape))
        ds.attrs[H.UNIT] = _ascii(H.OBS_UNITS.get(name, ""))
        return ds

    # -- writing ------------------------------------------------------------------
    def add_probes(self, specs: Sequence["P.ProbeSpec"], h: float) -> None:
        """Create the groups of probes the file does not hold yet (``/probes/<name>``)."""
        self._probes.update(P.create_groups(self.f, specs, h))
        self.f.flush()

    def append_probe(self, name: str, step: int, time: float, value) -> None:
        """Add one sample of a probe; it reaches the file with the next frame,
        checkpoint or status write (and is flushed with it)."""
        st, tm, va = self._pending.setdefault(name, ([], [], []))
        st.append(int(step))
        tm.append(float(time))
        va.append(np.asarray(value, np.float64))
        if len(st) >= PENDING_ROWS:
            self._write_pending()

    def _write_pending(self) -> None:
        """Append the observables and probe samples kept in memory to their datasets (no flush)."""
        if self._pending_obs:
            self._write_observables()
        for name, (st, tm, va) in self._pending.items():
            P.append(self._probes[name], st, tm, va)
        self._pending.clear()

    def probe_counts(self) -> dict[str, int]:
        """Samples of each probe so far (in the file and pending), by name."""
        return {name: int(ds[0].shape[0]) + len(self._pending.get(name, ((),))[0])
                for name, ds in self._probes.items()}

    def room_needed(self, state_bytes: int) -> int:
        """Bytes the next frame and checkpoint may take on disk at most: a new chunk of
        every frame and observable dataset (HDF5 allocates whole chunks), the
        pending observable and probe rows, the engine state once more (a slot's
        first write), and 2 MiB for HDF5's metadata."""
        chunk = 0
        for ds in (*self._value.values(), self._edges, self._step, self._time, *self._obs.values(),
                   self._obs_step, self._obs_time):
            c = ds.chunks or ds.shape
            chunk += int(np.prod(c)) * ds.dtype.itemsize
        pending = sum(rows.nbytes for _, rows in self._pending_obs)
        pending += sum(8 * 3 * len(st) for st, _, _ in self._pending.values())
        return chunk + pending + int(state_bytes) + (2 << 20)

    def write_frame(self, step: int, time: float, data: dict[str, np.ndarray]) -> None:
        """Append one frame (fields in particle-id order) and flush."""
        self._write_pending()
        for name in self.fields:
            _append(self._value[name], data[name])
        _append(self._edges, self.domain_hi - self.domain_lo)
        _append(self._step, step)
        _append(self._time, time)
        self.frames += 1
        link_frame(self.f, self.frames - 1, self.fields)
        self.f.flush()
        # the sidecar names every frame: rewritten after each would cost O(frames^2) in all, so at
        # most every XDMF_SECONDS (and at close); a kill leaves it at most that far behind the file
        if _clock() - self._xdmf_at >= XDMF_SECONDS:
            self.write_xdmf()

    def append_observables(self, first_step: int, obs: np.ndarray) -> None:
        """Add per-step observable rows (steps first_step, first_step + 1, ...); they
        reach the file with the next frame, checkpoint or status write."""
        k = obs.shape[0]
        if k == 0:
            return
        self._pending_obs.append((int(first_step), np.array(obs, dtype=np.float64)))
        self._pending_rows += k
        if self._pending_rows >= PENDING_ROWS:
            self._write_pending()

    def _write_observables(self) -> None:
        steps = np.concatenate([np.arange(s, s + o.shape[0]) for s, o in self._pending_obs])
        obs = np.concatenate([o for _, o in self._pending_obs])
        self._pending_obs.clear()
        self._pending_rows = 0
        k = obs.shape[0]
        n0 = self._obs_step.shape[0]
        self._obs_step.resize(n0 + k, axis=0)
        self._obs_step[n0:] = steps
        self._obs_time.resize(n0 + k, axis=0)
        self._obs_time[n0:] = obs[:, L.O_TIME]
        for col, name in L.OBS_NAMES.items():
            if name == "time":
                continue
            ds = self._obs[name]
            ds.resize(n0 + k, axis=0)
            ds[n0:] = obs[:, col]
        ds = self._obs[H.MOMENTUM]
        ds.resize(n0 + k, axis=0)
        ds[n0:] = obs[:, L.O_MOM:L.O_MOM + self.dim]

    # -- checkpoints ----------------------------------------------------------------
    def write_checkpoint(self, arrays: dict[str, np.ndarray], attrs: dict[str, Any]) -> int:
        """Write the engine state into the spare checkpoint slot and flush; returns the slot.

        The slot becomes the valid checkpoint with :meth:`commit_checkpoint`,
        once the frame written right after it is flushed (:mod:`sphrun.checkpoint`).
        Observables and probe samples kept in memory are written first (and flushed with it)."""
        self._write_pending()
        return checkpoint.write(self.f, arrays, attrs, frames=self.frames + 1,  # counts the frame written after
                                observed_steps=self._obs_step.shape[0])

    def commit_checkpoint(self, slot: int) -> None:
        checkpoint.commit(self.f, slot)

    @classmethod
    def reopen(cls, path: Path) -> "TrajectoryWriter":
        """Open an existing trajectory to continue it from its checkpoint: frames and
        observables written after the checkpoint are dropped, and so are probe
        samples after the checkpoint's step (the step of its frame).  The caller has
        found the file whole with :func:`resumable` first (``sphrun.runner.resume``
        does, read-only), since this changes it."""
        self = cls.__new__(cls)
        self.path = Path(path)
        self.f = h5py.File(self.path, "r+", rdcc_nbytes=CHUNK_CACHE)
        f = self.f
        pos = f[H.field(H.POSITION)]
        self._step, self._time = pos[H.STEP], pos[H.TIME]
        self.fields = _field_names(f)
        self.fields.sort(key=lambda n: (n != H.POSITION, n))
        self._value = {n: f[H.field(n)][H.VALUE] for n in self.fields}
        self._edges = f[H.EDGES][H.VALUE]
        self.n = int(f[H.MASS].shape[0])
        box = f[H.BOX]
        self.dim = int(box.attrs[H.BOX_DIMENSION])
        self.domain_lo = np.asarray(box.attrs[H.BOX_ORIGIN], float)
        self.domain_hi = self.domain_lo + self._edges[0]  # a committed checkpoint has its frame
        self._obs = {n: g[H.VALUE] for n, g in f[H.OBSERVABLES].items()}
        self._obs_step, self._obs_time = _series_clock(f)
        self.xmf_path = self.path.with_suffix(".xdmf")
        self._xdmf_at = -math.inf
        frames, nobs = checkpoint.extent(f)
        for ds in (self._step, self._time, self._edges, *self._value.values()):
            ds.resize(frames, axis=0)
        for ds in (self._obs_step, self._obs_time, *self._obs.values()):
            ds.resize(nobs, axis=0)
        self.frames = frames
        drop_frames_from(f, frames)
        _static_arrays(f, self.n, int(f[H.PARAMETERS].attrs.get(H.FLUID_PARTICLES, self.n)))
        last_step = int(self._step[frames - 1])  # the frame written with the checkpoint
        self._probes = P.existing(f)
        self._pending = {}
        self._pending_obs = []
        self._pending_rows = 0
        for ds in self._probes.values():
            P.truncate(ds, last_step)
        return self

    def read_observables(self) -> np.ndarray:
        """The observables written so far, as rows in the engine's obs layout."""
        self._write_pending()
        k = self._obs_step.shape[0]
        obs = np.zeros((k, L.N_OBS))
        obs[:, L.O_TIME] = self._obs_time[...]
        for col, name in L.OBS_NAMES.items():
            if name != "time":
                obs[:, col] = self._obs[name][...]
        obs[:, L.O_MOM:L.O_MOM + self.dim] = self._obs[H.MOMENTUM][...]
        return obs

    def set_status(self, status: str, reason: str = "", step: int = -1, time: float = float("nan"),
                   particles: Optional[np.ndarray] = None) -> None:
        self._write_pending()
        _status_attrs(self.f, status, reason, step, time, particles)
        self.f.flush()

    def set_summary(self, summary: dict[str, Any]) -> None:
        g = self.f.require_group(H.SUMMARY)
        for k, v in summary.items():
            if isinstance(v, (int, float, str, np.integer, np.floating)):
                g.attrs[k] = v
        if summary.get("warnings"):
            g.attrs[H.WARNINGS] = np.array(summary["warnings"], dtype=_STR)
        self.f.flush()

    def close(self) -> None:
        if self.f.id.valid:
            try:
                self._write_pending()
                if self.frames:
                    self.write_xdmf()
            finally:
                self.f.close()

    def write_xdmf(self) -> None:
        """(Re)write the XDMF 3 sidecar for the frames written so far."""
        write_xdmf(self.xmf_path, self.path.name, self.n, self._time[...], self.fields)
        self._xdmf_at = _clock()


# ------------------------------------------------------------------------ reading
class Frames:
    """One field's frames in a trajectory file, read on demand: ``[frames][N](...)``.

    ``frames[k]`` (negative k from the end), ``frames[a:b]`` and a list of
    frames read just those frames from the file, each access opening it afresh
    (without HDF5's lock, as :func:`load`), so one frame of a 10^7-particle run
    costs one frame's memory.  Integers and slices of step 1 past the frame
    axis read just those values; a strided one (``frames[ks, ::100]``, every
    100th particle) reads one frame at a time and keeps what it picks, so
    thinned frames cost what they keep.
    ``np.asarray(frames)`` and any other index read every frame.  The frame count
    is the one :func:`load` saw: frames a running run appends later are not
    shown.  A read that finds the file damaged raises
    :class:`sphrun.integrity.DamagedTrajectory`."""

    def __init__(self, path: Path, name: str, shape: tuple[int, ...], dtype):
        self.path, self.name = Path(path), name
        self.shape, self.dtype = tuple(int(k) for k in shape), np.dtype(dtype)

    ndim = property(lambda self: len(self.shape))
    size = property(lambda self: int(np.prod(self.shape)))

    def __len__(self) -> int:
        return self.shape[0]

    def __repr__(self) -> str:
        return f"Frames({str(self.path)!r}, {self.name!r}, shape={self.shape})"

    def _read(self, sel) -> np.ndarray:
        with reading(self.path), open_for_reading(self.path) as f:
            return f[self.name][sel]

    def _contiguous(self, rest: tuple):
        """``rest`` (the index past the frame axis) as a selection HDF5 reads in
        one piece (integers, and slices of step 1, made non-negative), else None.
        A strided slice is not passed on: HDF5 reads it 10-100 times slower than
        the whole frame, which numpy then strides."""
        if len(rest) > len(self.shape) - 1:
            return None
        out = []
        for r, n in zip(rest, self.shape[1:]):
            if isinstance(r, (int, np.integer)) and not isinstance(r, bool) and -n <= int(r) < n:
                out.append(int(r) % n)
                continue
            start, stop, step = r.indices(n) if isinstance(r, slice) else (0, 0, 0)
            if step != 1 or stop <= start:
                return None
            out.append(slice(start, stop))
        return tuple(out)

    def _frame(self, k: int, rest: tuple) -> np.ndarray:
        sel = self._contiguous(rest)
        if sel is not None:
            return self._read((k, *sel))
        if not rest:
            return self._read(k)
        picked = self._read(k)[rest]
        return picked.copy() if picked.base is not None else picked  # not a view holding the whole frame

    def __getitem__(self, key):
        k0, rest = (key[0], key[1:]) if isinstance(key, tuple) and key else (key, ())
        nf = self.shape[0]
        if isinstance(k0, (int, np.integer)) and not isinstance(k0, bool):
            k = int(k0) + (nf if int(k0) < 0 else 0)
            if not 0 <= k < nf:
                raise IndexError(f"frame {int(k0)} of {nf}")
            return self._frame(k, rest)
        if isinstance(k0, slice) and k0.indices(nf)[2] > 0:
            start, stop, step = k0.indices(nf)
            if stop <= start:
                out = np.empty((0, *self.shape[1:]), self.dtype)
                return out[(slice(None), *rest)] if rest else out
            sel = self._contiguous(rest) if rest else ()
            if sel is not None:
                return self._read((slice(start, stop, step), *sel))
            return np.stack([self._frame(k, rest) for k in range(start, stop, step)])
        idx = np.asarray(k0) if isinstance(k0, (list, np.ndarray)) else None
        if idx is not None and idx.ndim == 1 and idx.dtype.kind in "iu" and idx.size:
            # a list of frames (a player's thinned frames): one at a time, each subsampled as it is read
            return np.stack([self[(int(k), *rest)] for k in idx])
        return np.asarray(self)[key]

    def astype(self, dtype) -> np.ndarray:
        return np.asarray(self, dtype=dtype)

    def __array__(self, dtype=None, copy=None):
        out = self._read(slice(0, self.shape[0])) if self.shape[0] else np.empty(self.shape, self.dtype)
        return out.astype(dtype, copy=False) if dtype is not None else out


@dataclass
class Trajectory:
    """A run read back from its trajectory file."""

    path: Path
    dim: int
    n: int
    step: np.ndarray
    time: np.ndarray
    fields: dict[str, "Frames"]        # name -> [frames][N](...), read on demand
    mass: np.ndarray
    observables: dict[str, np.ndarray]  # name -> per-step values (incl. "time", "step")
    config: str
    terms: list[str]
    status: str
    status_reason: str
    status_step: int
    status_time: float
    status_particles: np.ndarray
    parameters: dict[str, Any] = field(default_factory=dict)
    summary: dict[str, Any] = field(default_factory=dict)

    def scene(self):
        """The run's resolved scene config (sphrun.config.SceneConfig)."""
        from .config import parse_config
        from .safe_yaml import parse as parse_yaml

        with reading(self.path, "read the scene"):
            scene = parse_yaml(self.config)
        return parse_config(scene, str(self.path))

    @property
    def fluid(self) -> int:
        """Number of fluid particles: ids [fluid, n) are boundary particles."""
        return int(self.parameters.get(H.FLUID_PARTICLES, self.n))

    @property
    def position(self) -> Frames:
        return self.fields["position"]

    @property
    def velocity(self) -> Frames:
        return self.fields["velocity"]

    @property
    def density(self) -> Frames:
        return self.fields["density"]

    @property
    def pressure(self) -> Frames:
        return self.fields["pressure"]

    @cached_property
    def probes(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """The run's probes: name -> (time [s], value), read on first use
        (:func:`sphrun.probes.read_probes`; empty for a run without probes)."""
        return P.read_probes(self.path)


def _s(v: Any) -> Any:
    return v.decode("utf-8", "replace") if isinstance(v, bytes) else v


def read_status(path: str | Path) -> str:
    """A run's status (completed, unstable, ...) without reading its frames."""
    path = Path(path)
    if path.is_dir():
        path = path / "trajectory.h5"
    with reading(path), open_for_reading(path) as f:
        return str(_s(f[H.PARAMETERS].attrs.get(H.STATUS, "unknown")))


def load(path: str | Path) -> Trajectory:
    """Read a trajectory file (or a run folder holding ``trajectory.h5``): its
    metadata, observables and mass now, its fields' frames on demand
    (:class:`Frames`: ``tr.position[-1]`` reads the last frame's positions only).

    Readers open without HDF5's file lock (``locking=False``), so ``info`` and
    ``report`` read a run that is still writing (it flushes after each frame);
    writers are kept apart by the run folder's own lock (sphrun.runner.lock_folder).
    A damaged file is one :class:`sphrun.integrity.DamagedTrajectory` naming it."""
    path = Path(path)
    if path.is_dir():
        path = path / "trajectory.h5"
    with reading(path), open_for_reading(path) as f:
        check_layout(f)
        pos = f[H.field(H.POSITION)]
        # a running run appends as this reads: take the frames and steps every series already holds
        nf = min([pos[H.STEP].shape[0], pos[H.TIME].shape[0]]
                 + [f[H.field(name)][H.VALUE].shape[0] for name in _field_names(f)])
        fields = {}
        for name in _field_names(f):
            ds = f[H.field(name)][H.VALUE]
            fields[name] = Frames(path, ds.name, (nf, *ds.shape[1:]), ds.dtype)
        step, time = _series_clock(f)
        no = min([step.shape[0], time.shape[0]] + [g[H.VALUE].shape[0] for g in f[H.OBSERVABLES].values()])
        obs = {name: g[H.VALUE][:no] for name, g in f[H.OBSERVABLES].items()}
        obs["time"] = time[:no]
        obs["step"] = step[:no]
        pa = f[H.PARAMETERS]
        attrs = {k: _s(v) for k, v in pa.attrs.items()}
        summary = {k: _s(v) for k, v in f[H.SUMMARY].attrs.items()} if H.SUMMARY in f else {}
        return Trajectory(
            path=path, dim=int(f[H.BOX].attrs[H.BOX_DIMENSION]), n=int(f[H.MASS].shape[0]),
            step=pos[H.STEP][:nf], time=pos[H.TIME][:nf], fields=fields, mass=f[H.MASS][...],
            observables=obs, config=text(f[H.CONFIG][()], H.CONFIG),
            terms=[text(t, H.TERMS) for t in f[H.TERMS][...]], status=str(attrs.get(H.STATUS, "unknown")),
            status_reason=str(attrs.get(H.STATUS_REASON, "")), status_step=int(attrs.get(H.STATUS_STEP, -1)),
            status_time=float(attrs.get(H.STATUS_TIME, float("nan"))),
            status_particles=np.asarray(pa.attrs.get(H.STATUS_PARTICLES, []), dtype=np.int64),
            parameters=attrs, summary=summary,
        )
