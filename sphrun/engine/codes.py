"""Codes shared by the compiled engine and the Python front end.

Each compiled step writes one row of per-step observables into ``obs``; the
engine's running values (time, next dt, energy reference, ...) live in the
small ``counters`` array; status and time-step-limit codes are small
integers.  Each list below is written once, in order, and its index constants
are taken from it, so a column or code never has two numbers.
"""

# ---- obs: per-step observables, one row per step (momentum takes 3 columns)
OBS_COLUMNS = ("time", "dt", "dt_limit", "cfl", "courant", "kinetic_energy", "thermal_energy",
               "potential_energy", "momentum", "momentum_y", "momentum_z", "max_speed", "max_sound_speed",
               "max_density_deviation", "mean_neighbours", "list_rebuilt")
(O_TIME, O_DT,
 O_LIMIT,         # limiting criterion of dt (LIMIT_*)
 O_CFL,           # paper's CFL number u_max dt / dx
 O_COURANT,       # (c + |u|)max dt / h
 O_EKIN, O_ETHERM, O_EPOT,
 O_MOM, _O_MOM_Y, _O_MOM_Z,  # momentum, 3 columns
 O_UMAX, O_CMAX,
 O_RHO_DEV,       # max |rho - rho0| / rho0
 O_NEIGHBOURS,    # mean number of neighbours (excluding self)
 O_REBUILT,       # 1 where the step rebuilt the neighbour list (and sorted by cell)
 ) = range(len(OBS_COLUMNS))
N_OBS = len(OBS_COLUMNS)
#: the scalar observables by column, as named in output files (momentum is written as one vector)
OBS_NAMES = {k: name for k, name in enumerate(OBS_COLUMNS) if not name.startswith("momentum")}

# ---- counters: the values the engine updates during a run
COUNTERS = ("time", "dt_next", "limit_next", "energy0", "energy_scale", "h_min", "h_capped")
(C_TIME,
 C_DT_NEXT,       # the step the next call to advance takes
 C_LIMIT_NEXT,    # its limiting criterion
 C_E0,            # initial total energy (set after initialize)
 C_E_SCALE,       # energy scale: max(|E0|, largest kinetic energy seen)
 C_HMIN,          # adaptive h: smallest h of the last evaluation (time-step limits)
 C_HCAPPED,       # adaptive h: particle-evaluations whose h was held at kernel.h_max
 ) = range(len(COUNTERS))
N_COUNTERS = len(COUNTERS)

# ---- dt limits
LIMIT_NAMES = ("convective", "force", "viscous", "fixed", "end_time", "dt_max")
LIMIT_CONVECTIVE, LIMIT_FORCE, LIMIT_VISCOUS, LIMIT_FIXED, LIMIT_END, LIMIT_MAX = range(len(LIMIT_NAMES))

# ---- step status
STATUS_NAMES = ("ok", "non-finite value", "CFL number above its bound", "particle left the domain",
                "density out of bounds", "energy grew beyond its bound", "fluid particle inside a wall",
                "non-positive thermal energy (ideal gas)",
                "time step too small to reach the end (below 1e-12 of time.end)")
S_OK, S_NONFINITE, S_CFL, S_DOMAIN, S_DENSITY, S_ENERGY, S_WALL, S_POSITIVITY, S_DT = range(len(STATUS_NAMES))
#: the smallest time step, as a fraction of time.end: below it a run would take 1e12 steps (S_DT)
DT_FLOOR = 1e-12
N_STATUS = len(STATUS_NAMES)
#: checks a scene may set to warn instead of stop (checks.warn), by status code
CHECK_KEYS = {"cfl": S_CFL, "domain": S_DOMAIN, "density": S_DENSITY, "energy": S_ENERGY, "wall": S_WALL,
              "positivity": S_POSITIVITY}
