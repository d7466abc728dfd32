"""The control core's arrays, declared once: the state ``st``, the telemetry ``tel`` and
the scratch regions, each entry with its size, unit and meaning (the tables below, one
region a line: ``name | size | unit | description``).

Like the parameters (:mod:`autopilot.params`), the integer offsets the kernels use are
generated from the declaration at import time, before any kernel is compiled (numba
reads module-level ints as compile-time constants): ``S_<NAME>`` into ``st``,
``T_<NAME>`` into ``tel``, ``W_<NAME>`` into the scratch array, and ``S_N``, ``T_N``,
``W_N`` the lengths. Entries follow one another with no hole and no overlap; every
stage of the core has its own scratch regions. A size taken from another module is the
size that module's kernel reads or writes (the FDD work area, the FT gain cache, ...).

The state is what the core carries from one tick to the next; the telemetry is what it
reports each tick (the node writes it as the flight log's columns,
:func:`telemetry_columns`); the scratch regions hold nothing between ticks (every stage
writes its regions before it reads them).
"""
from __future__ import annotations

from dataclasses import dataclass

from ..estimation import effectiveness as effm
from ..estimation import fdd as fddm
from ..laws import allocation as alloc
from ..laws import fault_free as ff
from ..laws import fault_tolerant as ft
from ..laws import ft_ism as fti
from ..laws import ft_ntsmc as ftn
from ..laws import ft_rotation as ftr


@dataclass(frozen=True)
class Region:
    """One named block of an array: ``size`` float64 values in ``unit``."""

    name: str
    size: int
    unit: str
    description: str


# sizes that other modules own (the size their kernels read or write), by name for the tables
SIZES: dict[str, int] = {
    "E_N": effm.E_N, "E_AX": effm.E_AX, "CF_N": ff.CF_N, "K_CACHE_N": ft.K_CACHE_N,
    "FDD_WORK_N": fddm.FDD_WORK_N, "OUTER_N": ff.OUTER_N, "ATT_WORK_N": ff.ATT_WORK_N,
    "FT_INNER_WORK_N": ft.FT_INNER_WORK_N, "ALLOC4_WORK_N": alloc.ALLOC4_WORK_N,
    "NTSMC_WORK_N": ftn.NTSMC_WORK_N, "NTSMC_TEL_N": ftn.NTSMC_TEL_N, "ISM_N": fti.ISM_N,
    "ROT_N": ftr.ROT_N,
}


def table(text: str, sizes: dict[str, int] = SIZES) -> tuple[Region, ...]:
    """Regions from a text table, one a line: ``name | size | unit | description``.

    ``size`` is an integer or a name in ``sizes``. Blank lines and lines starting with ``#``
    are skipped. Raises ValueError naming the line that does not have four cells or whose
    size is neither.
    """
    out = []
    for line in text.splitlines():
        row = line.strip()
        if not row or row.startswith("#"):
            continue
        cells = [c.strip() for c in row.split("|")]
        if len(cells) != 4:
            raise ValueError(f"layout: {row!r}: want 'name | size | unit | description'")
        name, size, unit, description = cells
        if size in sizes:
            n = sizes[size]
        else:
            try:
                n = int(size)
            except ValueError:
                raise ValueError(f"layout: {row!r}: size {size!r} is neither an integer nor one of "
                                 f"{sorted(sizes)}") from None
        out.append(Region(name, n, unit, description))
    return tuple(out)


STATE = table("""
    # name     | size      | unit          | description
    # the core: arming, time, the switch
    armed      | 1         |               | 1 armed
    inair      | 1         |               | 1 once airborne since arming
    t          | 1         | s             | controller time (this tick's measurement's, in the call)
    lost       | 1         |               | rotor the FT law flies for (1..4; pending or confirmed) or 0
    t_switch   | 1         | s             | time of the switch to the fault-tolerant controller
    # reference (laws/reference.py) and the navigator's commands
    ref        | 9         | m, m/s, m/s^2 | reference position, velocity, acceleration
    tgt        | 3         | m             | target position
    yawd       | 1         | rad           | desired yaw
    vxy        | 1         | m/s           | horizontal speed limit in force (<= 0: MPC_XY_VEL_MAX)
    vz         | 1         | m/s           | vertical speed limit in force (<= 0: MPC_Z_VEL_MAX)
    # estimation (estimation/estimators.py)
    init       | 1         |               | 1 once the estimators were started in the air
    kappa      | 1         |               | thrust scale (estimation/thrust_scale.py)
    eff        | E_N       |               | RLS state of the roll/pitch effectiveness fit
    eff_t      | 1         | s             | time the roll/pitch effectiveness fit has run
    # after-loss estimates (estimation/after_loss.py)
    yeff       | E_AX      |               | RLS state of the yaw-axis fit (estimation/effectiveness.py)
    iscale_est | 1         |               | inertia scale I_true / I_nom (fault-free or yaw-axis fit)
    isc_ff     | 1         |               | 1 if the inertia scale at the switch is fault-free flight's
    kr         | 1         | N m s         | on-line estimate of the rotational drag kr
    # laws (laws/fault_free.py, laws/fault_tolerant.py)
    int        | 3         | m s           | integral of the position error, fault-free law (clamped)
    ftint      | 3         | m s           | integral of the position error, FT law (clamped)
    cf         | CF_N      | rad, rad/s    | command filter: phi_f, phi_f', theta_f, theta_f'
    tau_act    | 1         | N m           | FT internal model of the pair torque (rotor lag, eq. 4)
    nprev      | 3         |               | FT: previous desired thrust direction (world)
    ndot       | 3         | 1/s           | FT: filtered rate of the desired thrust direction (world)
    gslow      | 2         | rad/s^2       | FT: filtered inner-loop disturbance (p, q), equilibrium
    ftk        | K_CACHE_N |               | FT gain cache: K and the spin r, kr, inertia scale of K
    ftism      | ISM_N     | rad/s, N m    | FT ISM (laws/ft_ism.py): integral, w_a0, tau_s,act
    ftrot      | ROT_N     |               | FT command turn fit (laws/ft_rotation.py): command, reached, fit
""")

TELEMETRY = table("""
    # name     | size      | unit          | description
    loe        | 4         |               | FDD loss of effectiveness l_1..l_4 (held + slow residual)
    lost       | 1         |               | rotor the FT law flies for (1..4; pending or confirmed) or 0
    t_switch   | 1         | s             | time of the switch to the fault-tolerant controller
    fhat       | 3         | N             | disturbance the laws compensate: wind + (kappa - 1) T
    fnde       | 3         | N             | NDE wind estimate (eq. 62-63)
    fsmd       | 3         | N             | SMD wind estimate (eq. 64)
    gnde       | 3         | rad/s^2       | NDE inner-loop estimate (eq. 65-66)
    gsmd       | 3         | rad/s^2       | SMD inner-loop estimate (eq. 67)
    att_d      | 2         | rad           | desired roll, pitch
    uf         | 1         | N             | collective thrust command
    tau        | 3         | N m           | torque command (tp, tq, tr)
    ref        | 9         | m, m/s, m/s^2 | reference position, velocity, acceleration
    res        | 3         | N m           | FDD torque residual
    kr         | 1         | N m s         | rotational drag in use (the estimate after a loss)
    iscale     | 1         |               | inertia scale estimate (the FT law's after a loss)
    ft_nt      | NTSMC_TEL_N | rad, rad, N m | NTSMC s, y / ISM sigma, tau_s; terminal torque; tau_cmd
    ft_rot     | 1         | rad           | FT position command's turn (laws/ft_rotation.py); 0: none
    fdd_stat   | 1         |               | FDD decision statistic over its threshold D / FDD_H; 0 not judged
    fdd_judge  | 1         |               | 1 while the FDD judges (airborne, inertia estimate in use)
    fdd_mode   | 1         |               | FDD state: 0 monitoring, 2 pending confirmation, 3 confirmed
    fdd_cand   | 1         |               | FDD candidate rotor (1..4) deciding or pending, 0 none
    fdd_lam    | 1         |               | FDD loss estimate of the candidate, all its data
    fdd_lamc   | 1         |               | FDD loss estimate of the candidate from the data after the switch
    fdd_nsw    | 1         |               | FDD switches to the fault-tolerant law so far
    fdd_rotor  | 1         |               | rotor of the last switch (1..4), 0 none yet
    fdd_nrev   | 1         |               | FDD reverts to the fault-free law so far (losses not confirmed)
    fdd_nconf  | 1         |               | FDD confirmations so far
    fdd_t_rev  | 1         | s             | time of the last revert
    fdd_t_conf | 1         | s             | time of the last confirmation
""")

SCRATCH = table("""
    # name     | size            | unit          | description
    # applied wrench (model.py applied_wrench)
    alive      | 4               |               | 1 for a rotor believed healthy, 0 for the lost one
    wrench     | 4               | N, N m        | applied (uf, tp, tq, tr) of the ESC-reported speeds
    thrust     | 3               | N             | applied thrust vector (R e_z) uf, world frame
    # estimation
    inertia    | 3               | kg m^2        | nominal inertia (Ixx, Iyy, Izz)
    est_acc    | 3               | rad/s^2       | the estimators' model body-rate acceleration
    ghat       | 3               | rad/s^2       | inner-loop disturbance the laws compensate
    inertia_law | 3              | kg m^2        | inertia of the fault-free law and the FDD (estimated)
    ghat_law   | 3               | rad/s^2       | ghat re-referred to that inertia (the fault-free law's)
    acc_nom    | 3               | rad/s^2       | work of law_disturbance: nominal model acceleration
    acc_law    | 3               | rad/s^2       | work of law_disturbance: law model acceleration
    # detection
    fdd        | FDD_WORK_N      |               | FDD work (estimation/fdd.py detect)
    # laws
    outer      | OUTER_N         |               | outputs of laws/fault_free.py outer_loop
    eul_cmd    | 9               | rad(/s, /s^2) | desired Euler angles, their rates and accelerations
    att        | ATT_WORK_N      |               | work of laws/fault_free.py attitude_loop
    z_ref      | 3               | m, m/s, m/s^2 | height reference of the paper's FT law
    ft_t       | 3               | m/s^2         | FT required thrust per unit mass t, world frame
    g_eq       | 2               | rad/s^2       | disturbance left to the FT equilibrium
    ft_rot_b3  | 3               |               | work of laws/ft_rotation.py: body z in the world
    ft_inner   | FT_INNER_WORK_N |               | work of laws/fault_tolerant.py ft_inner
    ft_ntsmc   | NTSMC_WORK_N    |               | work of laws/ft_ntsmc.py ntsmc_inner
    cmd        | 4               | N, N m        | wrench the law asks for (uf, tp, tq, tr)
    # allocation (laws/allocation.py)
    alloc      | ALLOC4_WORK_N   |               | work of allocate4
    f          | 4               | N             | rotor thrust commands f_1..f_4
""")


def offsets(regions: tuple[Region, ...], prefix: str) -> dict[str, int]:
    """``{prefix + NAME: offset}`` for the regions in order, ``prefix + NAME + "_END"`` (the
    exclusive end) for the regions larger than one, and ``prefix + "N"``, the length.

    Raises ValueError for a name that is not a lower-case identifier, a size below 1, or
    two regions whose constants would clash (the same name, ``n``, ``x`` and ``x_end``).
    """
    out: dict[str, int] = {}
    o = 0
    for r in regions:
        if not (r.name.isidentifier() and r.name == r.name.lower()):
            raise ValueError(f"{prefix}: bad region name {r.name!r}")
        if r.size < 1:
            raise ValueError(f"{prefix}: region {r.name!r} has size {r.size}")
        keys = {prefix + r.name.upper(): o}
        if r.size > 1:
            keys[prefix + r.name.upper() + "_END"] = o + r.size
        for key in keys:
            if key in out or key == prefix + "N":
                raise ValueError(f"{prefix}: region {r.name!r} clashes with another ({key})")
        out.update(keys)
        o += r.size
    out[prefix + "N"] = o
    return out


def columns(regions: tuple[Region, ...]) -> list[str]:
    """One name per array entry: ``name`` for a region of one, ``name_0``.. for a larger one."""
    return [r.name if r.size == 1 else f"{r.name}_{i}" for r in regions for i in range(r.size)]


def telemetry_columns() -> list[str]:
    """Names of the telemetry vector's entries (``loe_0`` .. ``loe_3``, ``lost``, ...)."""
    return columns(TELEMETRY)


OFFSETS: dict[str, int] = {**offsets(STATE, "S_"), **offsets(TELEMETRY, "T_"), **offsets(SCRATCH, "W_")}
# Index constants for the kernels: S_REF, S_REF_END, ..., T_LOE, ..., W_ALIVE, ..., S_N, T_N, W_N
globals().update(OFFSETS)
