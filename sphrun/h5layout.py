"""The layout of ``trajectory.h5``: every HDF5 path and attribute name, written down once.

The writer (:class:`sphrun.io.TrajectoryWriter`, also when it reopens a file
to resume it), the reader (:func:`sphrun.io.load`), the checkpoint slots
(:mod:`sphrun.checkpoint`) and the XDMF sidecar (:mod:`sphrun.xdmf`) all
name the file's parts through this module.  The layout is H5MD 1.1
(https://www.nongnu.org/h5md/h5md.html)::

    /h5md                      version = [1, 1]; author/ (name), creator/ (name, version)
        modules/units          version = [1, 0], system = "SI": every value's unit attribute
                               is an SI unit string (m, s, kg m-3, ...)
    /particles/fluid
        box                    dimension, boundary = ["none", ...], sphrun_origin (lower corner;
                               H5MD has no box origin: positions are the scene's own)
            edges/{step,time,value}   domain lengths; step and time hard-linked to position's
        position/{step,time,value}    value: [frames][N][D]  (m); time in s
        velocity/ density/ pressure/ [internal_energy/] [temperature/]  (same step/time links)
        mass                   [N], time independent (kg)
        species                [N] int32, time independent: 0 fluid, 1 boundary particle
    /observables/<name>/{step,time,value}   one entry per time step, step and time shared
                               by all; momentum/value is [steps][D]; dt_limit/value holds
                               integer codes, named by its attribute names
    /xdmf                      vertices [N] (0 .. N-1); frame_<k>/<field>: HDF5 virtual
                               datasets over frame k of each field, [N][3] for position and
                               velocity, for the XDMF sidecar (sphrun.xdmf).  Not H5MD
    /parameters                config (resolved YAML text), terms, provenance attributes,
                               status attributes: status, status_reason, status_step,
                               status_time, status_particles
        summary                the run summary as attributes (warnings: a string array)
    /checkpoint                current = the committed slot; 0/, 1/: the engine state
                               (datasets) and its scalars (attributes), plus frames and
                               observed_steps, the extent of the file at that checkpoint,
                               and crc32, the checksum of the slot's arrays and attributes
    /probes/<name>/{step,time,value}   one row per sample of a probe (sphrun.probes):
                               value [k] or [k][D] (velocity); attributes quantity, at,
                               span, points, every, smoothing_length.  Not H5MD: the
                               samples of one probe share its own step/time

Every field, observable and time has a ``unit`` attribute (:data:`UNITS`,
:data:`OBS_UNITS`); the strings H5MD defines (units, box boundary, author and
creator) are fixed-length ASCII, as the specification recommends.
"""

from __future__ import annotations

# ------------------------------------------------------------------ groups and datasets
H5MD = "h5md"
AUTHOR = "h5md/author"
CREATOR = "h5md/creator"
FLUID = "particles/fluid"
BOX = "particles/fluid/box"
EDGES = "particles/fluid/box/edges"
MASS = "particles/fluid/mass"
OBSERVABLES = "observables"
PARAMETERS = "parameters"
CONFIG = "parameters/config"
TERMS = "parameters/terms"
SUMMARY = "parameters/summary"
CHECKPOINT = "checkpoint"
PROBES = "probes"
UNITS_MODULE = "h5md/modules/units"
SPECIES = "particles/fluid/species"
XDMF = "xdmf"
XDMF_VERTICES = "xdmf/vertices"

#: members of every time series (a field, the box edges, an observable)
STEP, TIME, VALUE = "step", "time", "value"
#: the members of particles/fluid that are not per-frame fields
NOT_FIELDS = ("box", "mass", "species")
#: the field whose step and time every other field links to
POSITION = "position"
#: the observable of the total momentum ([steps][D]) and the integer one of the dt criterion
MOMENTUM = "momentum"
DT_LIMIT = "dt_limit"

# ------------------------------------------------------------------ attributes
VERSION = "version"
NAME = "name"
UNIT = "unit"
BOX_DIMENSION = "dimension"
BOX_BOUNDARY = "boundary"
BOX_ORIGIN = "sphrun_origin"  # H5MD boxes have no origin: kept beside it
LIMIT_NAMES = "names"         # on dt_limit/value: the name of each code
STATUS = "status"
STATUS_REASON = "status_reason"
STATUS_STEP = "status_step"
STATUS_TIME = "status_time"
STATUS_PARTICLES = "status_particles"
FLUID_PARTICLES = "fluid_particles"  # provenance attribute: ids [fluid_particles, N) are boundary particles
WARNINGS = "warnings"                # summary attribute
CHECKPOINT_CURRENT = "current"
CHECKPOINT_FRAMES = "frames"
CHECKPOINT_OBSERVED = "observed_steps"
CHECKPOINT_DIGEST = "crc32"            # of the slot's arrays and other attributes (sphrun.integrity)
PROBE_QUANTITY = "quantity"          # on probes/<name>: pressure | density | velocity
PROBE_AT = "at"                      # the probe's point [m]
PROBE_SPAN = "span"                  # a sensor's extent [m] (zeros: a point)
PROBE_POINTS = "points"              # points averaged over the span
PROBE_EVERY = "every"                # the sampling interval [s]
PROBE_H = "smoothing_length"         # the h of the interpolation [m]

UNITS = {
    "position": "m", "velocity": "m s-1", "density": "kg m-3", "pressure": "Pa",
    "internal_energy": "J kg-1", "temperature": "K", "mass": "kg",
    "viscosity_alpha": "1", "time": "s",
}
#: units of the per-step observables (sphrun.engine.codes.OBS_COLUMNS; momentum as one vector).
#: In 1D and 2D, masses and energies are per unit area or length of the missing dimensions.
OBS_UNITS = {
    "dt": "s", "dt_limit": "1", "cfl": "1", "courant": "1", "kinetic_energy": "J", "thermal_energy": "J",
    "potential_energy": "J", "momentum": "kg m s-1", "max_speed": "m s-1", "max_sound_speed": "m s-1",
    "max_density_deviation": "1", "mean_neighbours": "1", "list_rebuilt": "1",
}


def field(name: str) -> str:
    """The group of a per-frame field (``particles/fluid/<name>``)."""
    return f"{FLUID}/{name}"


def observable(name: str) -> str:
    """The group of a per-step observable (``observables/<name>``)."""
    return f"{OBSERVABLES}/{name}"


def probe(name: str) -> str:
    """The group of one probe's samples (``probes/<name>``)."""
    return f"{PROBES}/{name}"


def checkpoint_slot(slot: int) -> str:
    """The group of one checkpoint slot (``checkpoint/0`` or ``checkpoint/1``)."""
    return f"{CHECKPOINT}/{slot}"
