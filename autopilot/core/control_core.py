"""The Python holder of the control kernel's arrays (one per vehicle) and the flight
layer's commands to it: arm, take off in the air, targets and speed limits."""
from __future__ import annotations

import numpy as np

from .. import model as md
from .. import params as pp
from ..estimation import fdd as fddm
from ..estimation.fdd_gains import kalman_gains
from ..estimation.nde import NDE_ROWS
from ..estimation.smd import SMD_ROWS
from . import layout as L
from .step import CONTROL_RATE_HZ, control_step


class _StateEntry:
    """One entry of the core state ``st``, read as a Python value of type ``kind``."""

    def __init__(self, offset: int, kind: type, doc: str):
        self.offset, self.kind, self.__doc__ = offset, kind, doc

    def __get__(self, core, owner=None):
        return self if core is None else self.kind(core.st[self.offset])


class ControlCore:
    """Holder of the kernel's arrays; one instance per vehicle.

    ``params`` is a :class:`autopilot.params.ParamStore`.  Call
    :meth:`refresh_params` after changing parameters (it recomputes the
    Kalman gains of the FDD).
    """

    armed = _StateEntry(L.S_ARMED, bool, "Armed (the kernel runs its stages).")
    lost_rotor = _StateEntry(L.S_LOST, int, "Rotor the fault-tolerant law flies for (1..4; the FDD's "
                                            "pending or confirmed decision), 0 none.")
    time = _StateEntry(L.S_T, float, "Controller time [s].")

    def __init__(self, params: pp.ParamStore):
        self.params = params
        self.st = np.zeros(L.S_N)
        self.st[L.S_KAPPA] = 1.0
        self.nde = np.zeros((NDE_ROWS, 3))
        self.smd = np.zeros((SMD_ROWS, 2))
        self.fdd = np.zeros(fddm.F_N)
        fddm.fdd_reset(self.fdd)
        self.scratch = np.zeros(L.W_N)  # kernel scratch; regions in autopilot.core.layout.SCRATCH
        self.w_cmd = np.zeros(4)
        self.tel = np.zeros(L.T_N)
        self.refresh_params()

    def refresh_params(self) -> None:
        self.prm = self.params.pack()
        dt = 1.0 / CONTROL_RATE_HZ
        inertia = (self.prm[md.I_IXX], self.prm[md.I_IYY], self.prm[md.I_IZZ])
        self.kal = kalman_gains(dt, self.prm[pp.I_FDD_RW], self.prm[pp.I_FDD_RV], self.prm[pp.I_FDD_QD],
                                self.prm[pp.I_FDD_QF], inertia, self.prm[md.I_M])

    @property
    def confirmed_rotor(self) -> int:
        """Rotor whose loss the FDD confirmed (1..4), 0 none (none yet while pending)."""
        return int(self.st[L.S_LOST]) if int(self.fdd[fddm.F_MODE]) == fddm.CONFIRMED else 0

    # --- commands from the flight layer ---
    def arm(self, armed: bool) -> None:
        self.st[L.S_ARMED] = 1.0 if armed else 0.0

    def start_airborne(self, x: float, y: float, z: float) -> None:
        """Armed, in the air, reference and target at (x, y, z) [m]."""
        self.st[L.S_ARMED] = 1.0
        self.st[L.S_INAIR] = 1.0
        self.st[L.S_REF:L.S_REF_END] = 0.0
        self.st[L.S_REF:L.S_REF + 3] = (x, y, z)
        self.st[L.S_TGT:L.S_TGT_END] = (x, y, z)

    def set_target(self, x: float, y: float, z: float, yaw: float | None = None) -> None:
        self.st[L.S_TGT:L.S_TGT_END] = (x, y, z)
        if yaw is not None:
            self.st[L.S_YAWD] = yaw

    def set_speed_limit(self, v_xy: float) -> None:
        """Horizontal speed limit [m/s] (DO_CHANGE_SPEED); <= 0 restores MPC_XY_VEL_MAX."""
        self.st[L.S_VXY] = v_xy

    def set_vertical_speed_limit(self, v_z: float) -> None:
        """Vertical speed limit [m/s] (landing); <= 0 restores MPC_Z_VEL_MAX."""
        self.st[L.S_VZ] = v_z

    def step(self, meas: np.ndarray) -> np.ndarray:
        """One tick; returns the rotor speed commands [rad/s] (a view, copy to keep)."""
        control_step(meas, self.prm, self.st, self.nde, self.smd, self.fdd, self.kal,
                     self.scratch, self.w_cmd, self.tel)
        return self.w_cmd
