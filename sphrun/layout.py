"""Index layout shared by the Python front end and the compiled engine.

The compiled step receives its real-valued parameters in one float64 array
``prm`` and writes one row of per-step observables into ``obs``; the names
below give each slot a meaning.  Status and time-step-limit codes are small
integers with names in :data:`STATUS_NAMES` and :data:`LIMIT_NAMES`.
"""

# ---- prm: real parameters of a scene
P_H = 0            # smoothing length h
P_SUPPORT2 = 1     # (2h)^2
P_WNORM = 2        # sigma / h^D
P_GNORM = 3        # sigma / h^(D+1)
P_RHO0 = 4
P_C0 = 5           # Tait reference sound speed
P_GAMMA = 6
P_P0 = 7           # Tait reference pressure rho0 c0^2 / gamma
P_ALPHA = 8
P_BETA = 9
P_ETA2 = 10        # (eta h)^2
P_NU = 11          # kinematic viscosity
P_BUOY_BETA = 12
P_T0 = 13
P_CV = 14
P_G = 15           # gravity, 3 slots (P_G, P_G+1, P_G+2)
P_DX = 18          # particle spacing, for the paper's CFL number
P_CFL = 19
P_FORCE_C = 20
P_VISC_C = 21
P_DT_FIXED = 22    # <= 0: adaptive
P_DT_MAX = 23
P_T_END = 24
P_CFL_MAX = 25
P_RHO_FACTOR = 26  # <= 0: off
P_E_GROWTH = 27    # bound on (E - E0) / scale; <= 0: off
P_E0 = 28          # initial total energy (set after initialize)
P_E_SCALE = 29     # energy scale: max(|E0|, largest kinetic energy seen)
P_WARN = 30        # N_STATUS (6) slots, indexed by status code: 1 = warn instead of stop
P_PERIOD = 36      # period (domain length) per axis, 3 slots; used along periodic axes only
P_PB = 39          # background pressure of the transport-velocity term
P_NFLUID = 40      # particles with ids >= this are boundary particles
P_HDX = 41         # adaptive h: h_i = hdx (m_i / rho_i)^(1/D)
P_HMAX = 42        # adaptive h: cap (the grid is built for it)
P_SIGMA = 43       # kernel normalisation sigma_D
P_HMIN = 44        # adaptive h: smallest h of the last evaluation (time-step limits)
P_SKIN = 45        # neighbour-list skin (length): the list is rebuilt once a particle moves skin/2
P_LIST2 = 46       # (support + skin)^2: the list's radius squared
N_PRM = 47

# ---- obs: per-step observables (one row per step)
O_TIME = 0
O_DT = 1
O_LIMIT = 2        # limiting criterion of dt (LIMIT_*)
O_CFL = 3          # paper's CFL number u_max dt / dx
O_COURANT = 4      # (c + |u|)max dt / h
O_EKIN = 5
O_ETHERM = 6
O_EPOT = 7
O_MOM = 8          # momentum, 3 slots
O_UMAX = 11
O_CMAX = 12
O_RHO_DEV = 13     # max |rho - rho0| / rho0
O_NEIGHBOURS = 14  # mean number of neighbours (excluding self)
O_REBUILT = 15     # 1 where the step rebuilt the neighbour list (and sorted by cell)
N_OBS = 16

OBS_NAMES = {
    O_TIME: "time", O_DT: "dt", O_LIMIT: "dt_limit", O_CFL: "cfl", O_COURANT: "courant",
    O_EKIN: "kinetic_energy", O_ETHERM: "thermal_energy", O_EPOT: "potential_energy",
    O_UMAX: "max_speed", O_CMAX: "max_sound_speed", O_RHO_DEV: "max_density_deviation",
    O_NEIGHBOURS: "mean_neighbours", O_REBUILT: "list_rebuilt",
}

# ---- dt limits
LIMIT_CONVECTIVE = 0
LIMIT_FORCE = 1
LIMIT_VISCOUS = 2
LIMIT_FIXED = 3
LIMIT_END = 4
LIMIT_MAX = 5
LIMIT_NAMES = ("convective", "force", "viscous", "fixed", "end_time", "dt_max")

# ---- step status
S_OK = 0
S_NONFINITE = 1
S_CFL = 2
S_DOMAIN = 3
S_DENSITY = 4
S_ENERGY = 5
N_STATUS = 6
STATUS_NAMES = ("ok", "non-finite value", "CFL number above its bound", "particle left the domain",
                "density out of bounds", "energy grew beyond its bound")
if P_WARN + N_STATUS > N_PRM:  # the layout itself: numba does not bounds-check prm
    raise RuntimeError("prm layout: the warn slots overrun N_PRM")
CHECK_KEYS = {"cfl": S_CFL, "domain": S_DOMAIN, "density": S_DENSITY, "energy": S_ENERGY}
