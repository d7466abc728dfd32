"""The control core (autopilot/core/): its arrays' layout, arming resets, the switch's
bookkeeping, and one tick of every stage on sane values."""
import math

import numpy as np
import pytest

from autopilot import core
from autopilot import model as md
from autopilot import params as pp
from autopilot.core import layout as L
from autopilot.core.borrowed import borrow
from autopilot.core.step import CONTROL_RATE_HZ, switch_to_ft
from autopilot.estimation import fdd as fddm
from autopilot.estimation.fdd_gains import kalman_gains
from autopilot.estimation.after_loss import drag_step, yaw_fit_step
from autopilot.estimation.effectiveness import E_AX, E_N, E_TH, eff_step, yaw_fit_reset
from autopilot.estimation.estimators import compensated_disturbance, estimators_start, estimators_step
from autopilot.estimation.nde import NDE_ROWS, NDE_THR
from autopilot.estimation.smd import SMD_ROWS
from autopilot.laws import fault_free as ff
from autopilot.laws import fault_tolerant as ftl
from autopilot.laws import ft_ism as fti
from autopilot.laws import ft_ntsmc as ftn
from autopilot.laws.allocation import ALLOC4_WORK_N, allocate4
from autopilot.laws.ft_rotation import ROT_N
from autopilot.laws.ft_stage import ft_step, spin_up_collective
from autopilot.laws.paper_ft import paper_ft_step
from autopilot.laws.reference import reference_step

PRM = pp.ParamStore().pack()
DT = 1.0 / CONTROL_RATE_HZ
B, ARM, KR, IZZ = PRM[md.I_B], PRM[md.I_L], PRM[md.I_KR], PRM[md.I_IZZ]
W_HOVER = math.sqrt(PRM[md.I_M] * PRM[md.I_G] / (4.0 * B))      # rad/s, nominal hover
INERTIA = np.array([PRM[md.I_IXX], PRM[md.I_IYY], PRM[md.I_IZZ]])    # kg m^2, nominal


def hover_meas(z=2.5):
    meas = np.zeros(16)
    meas[2] = z
    meas[12:16] = W_HOVER
    return meas


def flying(ticks=100, **params):
    store = pp.ParamStore()
    for k, v in params.items():
        store.set(k, v, save=False)
    c = core.ControlCore(store)
    c.start_airborne(0.0, 0.0, 2.5)
    for _ in range(ticks):
        c.step(hover_meas())
    return c


# ------------------------------------------------------------------ layout
@pytest.mark.parametrize("regions,prefix", [(L.STATE, "S_"), (L.TELEMETRY, "T_"), (L.SCRATCH, "W_")])
def test_layout_has_no_hole_and_no_overlap_and_covers_the_array(regions, prefix):
    off = L.offsets(regions, prefix)
    end = 0
    for r in regions:                       # each region starts where the one before ends
        start = off[prefix + r.name.upper()]
        assert start == end, r
        end = start + r.size
        if r.size > 1:
            assert off[prefix + r.name.upper() + "_END"] == end
    assert off[prefix + "N"] == end == sum(r.size for r in regions)
    # every entry belongs to exactly one region
    owner = np.zeros(end, dtype=int)
    for r in regions:
        start = off[prefix + r.name.upper()]
        owner[start:start + r.size] += 1
    assert np.all(owner == 1)
    # the module constants the kernels read are the generated ones
    for key, v in off.items():
        assert getattr(L, key) == v and getattr(core, key) == v


def test_the_core_arrays_have_the_declared_lengths():
    c = core.ControlCore(pp.ParamStore())
    assert c.st.shape == (L.S_N,) and c.tel.shape == (L.T_N,) and c.scratch.shape == (L.W_N,)
    assert c.st[L.S_KAPPA] == 1.0 and np.count_nonzero(c.st) == 1


def test_telemetry_columns_follow_the_layout():
    cols = core.telemetry_columns()
    assert len(cols) == L.T_N == len(set(cols))
    for r in L.TELEMETRY:
        start = getattr(L, "T_" + r.name.upper())
        names = cols[start:start + r.size]
        assert names == ([r.name] if r.size == 1 else [f"{r.name}_{i}" for i in range(r.size)])
    # the names the flight log has always had
    assert cols[core.T_LOE:core.T_LOE + 4] == ["loe_0", "loe_1", "loe_2", "loe_3"]
    assert cols[core.T_LOST] == "lost" and cols[core.T_T_SWITCH] == "t_switch"
    assert cols[core.T_FHAT] == "fhat_0" and cols[core.T_KR] == "kr" and cols[core.T_ISCALE] == "iscale"


def test_layout_declarations_refuse_bad_tables():
    assert L.table("a | 2 | m | one\n# comment\n\nb | E_AX | | two")[1].size == E_AX
    with pytest.raises(ValueError, match="four cells|want"):
        L.table("a | 2 | m")
    with pytest.raises(ValueError, match="neither an integer"):
        L.table("a | two | m | x")
    R = L.Region
    with pytest.raises(ValueError, match="clashes"):
        L.offsets((R("a", 1, "", ""), R("a", 2, "", "")), "S_")
    with pytest.raises(ValueError, match="clashes"):
        L.offsets((R("a", 2, "", ""), R("a_end", 1, "", "")), "S_")
    with pytest.raises(ValueError, match="clashes"):
        L.offsets((R("n", 1, "", ""),), "S_")
    with pytest.raises(ValueError, match="size"):
        L.offsets((R("a", 0, "", ""),), "S_")
    with pytest.raises(ValueError, match="bad region name"):
        L.offsets((R("A b", 1, "", ""),), "S_")


def test_state_entries_read_as_python_values():
    c = flying(ticks=3)
    assert c.armed is True and c.lost_rotor == 0 and isinstance(c.lost_rotor, int)
    assert c.time == pytest.approx(3 * DT) and isinstance(c.time, float)
    c.arm(False)
    assert c.armed is False


# ------------------------------------------------------------------ arming
def test_a_disarmed_tick_stops_the_rotors_and_resets_the_flight_state():
    c = core.ControlCore(pp.ParamStore())
    c.start_airborne(0.0, 0.0, 2.5)
    meas = hover_meas()
    meas[0] = 0.3                                   # a position error builds the integrals
    meas[6] = 0.05; meas[7] = -0.02                 # roll, pitch [rad]
    for _ in range(200):
        c.step(meas)
    assert c.st[L.S_INT] != 0.0 and c.st[L.S_FTINT] != 0.0 and c.st[L.S_INIT] == 1.0
    assert np.any(c.fdd != 0.0)
    c.arm(False)
    t0 = c.time
    w = c.step(meas)
    assert np.all(w == 0.0)
    np.testing.assert_array_equal(c.st[L.S_REF:L.S_REF_END], [0.3, 0.0, 2.5, 0, 0, 0, 0, 0, 0])
    assert np.all(c.st[L.S_INT:L.S_INT_END] == 0.0) and np.all(c.st[L.S_FTINT:L.S_FTINT_END] == 0.0)
    assert c.st[L.S_INAIR] == 0.0 and c.st[L.S_INIT] == 0.0
    np.testing.assert_array_equal(c.st[L.S_CF:L.S_CF_END], [0.05, 0.0, -0.02, 0.0])
    fresh = np.zeros(fddm.F_N)
    fddm.fdd_reset(fresh)
    np.testing.assert_array_equal(c.fdd, fresh)           # the FDD starts over
    assert c.time == pytest.approx(t0 + DT)


def test_armed_on_the_ground_the_estimators_rest_until_airborne():
    c = core.ControlCore(pp.ParamStore())
    c.arm(True)
    ground = hover_meas(z=0.0)
    ground[12:16] = 50.0
    for _ in range(50):
        c.step(ground)
    assert c.st[L.S_INAIR] == 0.0 and c.st[L.S_INIT] == 0.0
    assert c.st[L.S_KAPPA] == 1.0 and c.st[L.S_EFF_T] == 0.0
    assert np.all(c.tel[L.T_FNDE:L.T_GSMD_END] == 0.0)
    assert np.all(c.st[L.S_INT:L.S_INT_END] == 0.0)          # no integral on the ground
    c.step(hover_meas(z=0.31))                               # lifted off
    assert c.st[L.S_INAIR] == 1.0 and c.st[L.S_INIT] == 1.0
    assert c.st[L.S_EFF_T] == 0.0                            # the inertia fit waits for FT_EFF_Z
    c.step(hover_meas(z=PRM[pp.I_FT_EFF_Z] + 0.01))
    assert c.st[L.S_EFF_T] == pytest.approx(DT)


# ------------------------------------------------------------------ the switch
@pytest.mark.parametrize("lost", [1, 2, 3, 4])
def test_switch_bookkeeping_starts_the_ft_law_bumpless(lost):
    st = np.zeros(L.S_N)
    st[L.S_T] = 3.2
    st[L.S_INT:L.S_INT_END] = (0.1, -0.2, 0.3)
    st[L.S_FTINT:L.S_FTINT_END] = (0.5, 0.5, 0.5)
    st[L.S_EFF_T] = PRM[pp.I_FT_EFF_TC]                     # the fault-free fit is ready
    st[L.S_FTK:L.S_FTK_END] = 1.0
    w = np.array([190.0, 200.0, 210.0, 220.0])
    tau_pair = ftl.pair_torque(lost, w, ARM, B)
    switch_to_ft(st, lost, tau_pair, np.array([0.4, -0.3, 0.2]), 1.3, PRM)
    assert st[L.S_LOST] == lost and st[L.S_T_SWITCH] == 3.2
    f = B * w ** 2
    axis, pa, pb, idle = ftl.pair_layout(lost)
    # the internal model starts at the measured pair torque: tq = l (f3 - f1) or tp = l (f4 - f2)
    assert st[L.S_TAU_ACT] == tau_pair == pytest.approx(ARM * (f[pb] - f[pa]), rel=1e-12)
    assert (pa, pb) == ((0, 2) if lost in (2, 4) else (1, 3))
    np.testing.assert_array_equal(st[L.S_FTINT:L.S_FTINT_END], [0.0, 0.0, 0.3])
    assert st[L.S_KR] == KR and st[L.S_ISCALE_EST] == 1.3 and st[L.S_ISC_FF] == 1.0
    yeff = st[L.S_YEFF:L.S_YEFF_END]
    assert yeff[E_TH] == pytest.approx(1.0 / IZZ) and yeff[E_TH + 1] == pytest.approx(-KR / IZZ)
    assert st[L.S_FTK + 6] < 0.0                             # gain cache empty
    np.testing.assert_array_equal(st[L.S_GSLOW:L.S_GSLOW_END], [0.4, -0.3])


def test_switch_before_the_fault_free_fit_is_ready_uses_the_yaw_fit():
    st = np.zeros(L.S_N)
    st[L.S_EFF_T] = 0.5 * PRM[pp.I_FT_EFF_TC]
    switch_to_ft(st, 2, 0.0, np.zeros(3), 1.0, PRM)
    assert st[L.S_ISC_FF] == 0.0


def test_the_ft_height_integral_is_held_while_the_spin_up_asks_for_a_climb():
    """A rotor stopped in a hover 0.2 m below the reference: the FDD switches, the estimators see
    the yaw torque the pair's spin-up loses, and with FT_SU_AZ the spin-up asks for a climb
    (spin_up_collective > 0); while it does, the FT height integral does not grow (the climb is
    asked for, not an error). With FT_SU_AZ 0 the same ticks integrate the 0.2 m."""
    held = {}
    for az in (0.0, 3.0):
        c = flying(200, FT_SU_AZ=az)
        meas = hover_meas(z=2.3)
        meas[13] = 0.0                                   # one rotor stopped
        for _ in range(100):
            c.step(meas)
        lost = int(c.st[L.S_LOST])
        assert lost != 0
        boost = spin_up_collective(c.scratch[L.W_GHAT + 2], lost, c.st[L.S_T] - c.st[L.S_T_SWITCH],
                                   c.params.pack())
        held[az] = (c.st[L.S_FTINT + 2], boost)
    assert held[0.0][1] == 0.0 and held[3.0][1] > 0.5
    assert held[0.0][0] == pytest.approx(-0.2 * 100 * DT, rel=0.05)     # -0.2 m over 100 ticks
    assert abs(held[3.0][0]) < 0.1 * abs(held[0.0][0])


def test_a_detection_switches_once_stamped_with_the_tick_time():
    c = flying(ticks=100)
    c.fdd[fddm.F_LOST] = 3                   # the FDD's latched decision, as fdd_step returns it
    t_tick = c.time
    w = c.step(hover_meas()).copy()
    assert c.lost_rotor == 3 and c.tel[L.T_LOST] == 3.0
    assert c.st[L.S_T_SWITCH] == t_tick and c.tel[L.T_T_SWITCH] == t_tick
    # the FT law at once: the lost rotor off, the one opposite it idling, the pair carrying all
    axis, pa, pb, idle = ftl.pair_layout(3)
    assert w[2] == PRM[md.I_WMIN] and w[idle] == PRM[md.I_WMIN]
    assert w[pa] > W_HOVER and w[pb] > W_HOVER
    c.fdd[fddm.F_LOST] = 1                   # a later decision changes nothing: latched
    for _ in range(10):
        c.step(hover_meas())
    assert c.lost_rotor == 3 and c.st[L.S_T_SWITCH] == t_tick


@pytest.mark.parametrize("ft_law", [0, 1])
def test_every_branch_of_the_kernel_gives_finite_commands_and_telemetry(ft_law):
    c = flying(ticks=300, CTL_FT_LAW=ft_law)
    assert np.all(np.isfinite(c.w_cmd)) and np.all(np.isfinite(c.tel))      # fault-free
    c.fdd[fddm.F_LOST] = 2
    meas = hover_meas()
    meas[11] = 2.0                                                          # spinning
    for _ in range(300):
        c.step(meas)
        assert np.all(np.isfinite(c.w_cmd)) and np.all(np.isfinite(c.tel))
        assert np.all(c.w_cmd >= PRM[md.I_WMIN]) and np.all(c.w_cmd <= PRM[md.I_WMAX])
    assert c.tel[L.T_KR] > 0.0 and c.tel[L.T_ISCALE] > 0.0


def test_the_ft_stages_telemetry_is_zero_once_the_fault_free_law_flies_again():
    """The terminal terms (ft_nt) and the command's turn (ft_rot) are the FT stage's: after a
    revert to the fault-free law they read zero, not the FT stage's last values."""
    c = flying(ticks=100)
    c.fdd[fddm.F_LOST] = 2
    meas = hover_meas()
    meas[0] = 0.3; meas[11] = 4.0                            # off the target, spinning
    for _ in range(200):
        c.step(meas)
    assert c.lost_rotor == 2
    assert np.all(c.tel[L.T_FT_NT:L.T_FT_NT_END] != 0.0)     # the ISM's sigma, tau_s, terms
    c.tel[L.T_FT_ROT] = 0.4                                  # as a turn of the command leaves it
    c.fdd[fddm.F_LOST] = 0                                   # the FDD withdraws its decision
    c.step(hover_meas())
    assert c.lost_rotor == 0
    assert np.all(c.tel[L.T_FT_NT:L.T_FT_NT_END] == 0.0) and c.tel[L.T_FT_ROT] == 0.0


def test_a_tick_after_a_loss_advances_only_the_stages_state():
    """Targets, limits and flags stay as they were; the FT law's and the after-loss
    estimates' state moves."""
    c = flying(ticks=50)
    c.fdd[fddm.F_LOST] = 4
    meas = hover_meas()
    meas[0] = 0.2; meas[7] = 0.02; meas[11] = 3.0          # off the target, tilted, spinning
    c.step(meas)
    before = c.st.copy()
    c.step(meas)
    changed = {r.name for r in L.STATE
               if np.any(c.st[getattr(L, "S_" + r.name.upper()):][:r.size]
                         != before[getattr(L, "S_" + r.name.upper()):][:r.size])}
    assert changed <= {"t", "ref", "int", "ftint", "kappa", "kr", "iscale_est", "yeff", "tau_act",
                       "nprev", "ndot", "gslow", "ftk", "ftism", "ftrot"}
    assert {"t", "tau_act", "gslow"} <= changed
    assert ftl.K_CACHE_N == L.S_FTK_END - L.S_FTK


# ------------------------------------------------------------------ the stages, one tick each
def guarded(n, guard=8):
    """An array of n entries for a stage, NaN, followed by a NaN guard it must not touch."""
    return np.full(n + guard, np.nan)


def untouched(a, n):
    return bool(np.all(np.isnan(a[n:])))


def test_reference_stage_scales_the_limits_only_after_the_spin_up_hold():
    vmax = PRM[pp.I_MPC_XY_VEL_MAX]
    hold = PRM[pp.I_FT_VS_HOLD]
    sc = PRM[pp.I_FT_VEL_SCALE]
    assert sc < 1.0
    for lost, t_sw, limit in ((0, 0.0, vmax), (2, 0.5 * hold, vmax), (2, hold, sc * vmax)):
        ref = np.zeros(9)
        top = 0.0
        for _ in range(5000):
            reference_step(ref, np.array([50.0, 0.0, 0.0]), 0.0, 0.0, lost, t_sw, PRM, DT)
            top = max(top, math.hypot(ref[3], ref[4]))
        assert np.all(np.isfinite(ref))
        assert top == pytest.approx(limit, rel=1e-3), (lost, t_sw)
    # a commanded speed lowers the limit, never raises it
    ref = np.zeros(9)
    for _ in range(5000):
        reference_step(ref, np.array([50.0, 0.0, 0.0]), 0.5 * vmax, 0.0, 0, 0.0, PRM, DT)
    assert ref[3] == pytest.approx(0.5 * vmax, rel=1e-3)


def test_applied_wrench_leaves_out_the_lost_rotor():
    w = np.full(4, W_HOVER)
    eul = np.array([0.1, 0.0, 0.0])
    alive = guarded(4); wrench = guarded(4); thrust = guarded(3)
    md.applied_wrench(w, eul, 2, PRM, alive, wrench, thrust)
    f = B * W_HOVER ** 2
    np.testing.assert_array_equal(alive[:4], [1.0, 0.0, 1.0, 1.0])
    np.testing.assert_allclose(wrench[:4], [3 * f, ARM * f, 0.0, PRM[md.I_D] * f], rtol=1e-12, atol=1e-15)
    n = np.zeros(3)
    md.thrust_dir(0.1, 0.0, 0.0, n)
    np.testing.assert_allclose(thrust[:3], 3 * f * n, rtol=1e-12)
    assert untouched(alive, 4) and untouched(wrench, 4) and untouched(thrust, 3)


def _estimator_arrays():
    return (np.zeros((NDE_ROWS, 3)), np.zeros((SMD_ROWS, 2)), np.zeros(E_N),
            np.array([PRM[md.I_IXX], PRM[md.I_IYY], PRM[md.I_IZZ]]))


def test_estimation_stage_starts_at_rest_and_runs_in_the_air():
    meas = hover_meas()
    wrench = np.zeros(4); thrust = np.zeros(3)
    md.applied_wrench(meas[12:16], meas[6:9], 0, PRM, np.zeros(4), wrench, thrust)
    nde_b, smd_b, eff, inertia = _estimator_arrays()
    nde_b[:] = 9.0; smd_b[:] = 9.0
    estimators_start(meas, thrust, wrench, nde_b, smd_b, eff, inertia, PRM)
    assert nde_b[NDE_THR + 2, 0] == pytest.approx(thrust[2])     # the filters rest on the signal
    assert np.all(nde_b[:, 2] == 0.0) and np.all(smd_b[:, 1] == 0.0)
    assert eff[E_TH] == pytest.approx(1.0 / inertia[0])          # the fit on the nominal model
    outs = [guarded(3) for _ in range(4)]
    acc = guarded(3)
    kappa, eff_t = 1.0, 0.0
    for _ in range(100):
        kappa = estimators_step(meas, thrust, wrench, 0, 0.0, PRM, DT, nde_b, smd_b, kappa, acc, *outs)
        eff_t = eff_step(eff, eff_t, nde_b, PRM, DT)
    assert eff_t == pytest.approx(100 * DT) and 0.5 <= kappa <= 2.0
    assert np.all(np.isfinite(eff))
    # the exact hover of the nominal model: no disturbance to find (but the SMD's chattering,
    # about mu1 dt: 1.1e-3 measured)
    for o in outs:
        assert np.all(np.isfinite(o[:3])) and untouched(o, 3)
        np.testing.assert_allclose(o[:3], 0.0, atol=5e-3)
    assert untouched(acc, 3)


def test_compensated_disturbance_is_the_selected_estimate_plus_the_thrust_scale_part():
    bank = np.zeros((NDE_ROWS, 3))
    bank[NDE_THR:NDE_THR + 3, 0] = (0.1, -0.2, 4.9)
    fn, fs = np.array([1.0, 2.0, 3.0]), np.array([-1.0, -2.0, -3.0])
    gn, gs = np.full(3, 0.5), np.full(3, -0.5)
    f, g = guarded(3), guarded(3)
    for est, fe, ge in ((2, fn, gn), (1, fs, gs)):
        compensated_disturbance(est, fn, fs, gn, gs, 1.1, bank, f, g)
        np.testing.assert_allclose(f[:3], fe + 0.1 * bank[NDE_THR:NDE_THR + 3, 0], rtol=1e-12)
        np.testing.assert_array_equal(g[:3], ge)
    compensated_disturbance(0, fn, fs, gn, gs, 1.1, bank, f, g)
    assert np.all(f[:3] == 0.0) and np.all(g[:3] == 0.0) and untouched(f, 3) and untouched(g, 3)


def test_detection_stage_is_quiet_on_the_model_and_names_a_dead_rotor():
    inertia = np.array([PRM[md.I_IXX], PRM[md.I_IYY], PRM[md.I_IZZ]])
    gains = kalman_gains(DT, PRM[pp.I_FDD_RW], PRM[pp.I_FDD_RV], PRM[pp.I_FDD_QD], PRM[pp.I_FDD_QF],
                         inertia, PRM[md.I_M])
    fst = np.zeros(fddm.F_N)
    fddm.fdd_reset(fst)
    work = guarded(fddm.FDD_WORK_N)
    w = np.full(4, W_HOVER)
    meas = hover_meas()

    def detect(k):
        return fddm.detect(fst, w, meas, gains, 1.0, inertia, True, 1.0, PRM[pp.I_FDD_MDL_ERR], k * DT, PRM,
                           DT, work)
    for k in range(200):
        assert detect(k) == 0
    assert np.all(np.isfinite(fst)) and untouched(work, fddm.FDD_WORK_N)
    assert fst[fddm.F_STAT] == 0.0 and fst[fddm.F_MODE] == fddm.MONITOR
    # rotor 2 reports its speed but gives no thrust: the vehicle rolls the other way and sinks
    acc = np.zeros(3)
    md.body_rate_accel(0.0, 0.0, 0.0, ARM * B * W_HOVER ** 2, 0.0, 0.0, PRM, acc)
    found = 0
    for k in range(100):
        meas[9:12] = acc * (k + 1) * DT
        meas[5] = -B * W_HOVER ** 2 / PRM[md.I_M] * (k + 1) * DT
        found = detect(200 + k)
        if found:
            break
    assert found == 2 and k <= 2 and untouched(work, fddm.FDD_WORK_N)       # the 1st-3rd sample
    assert fst[fddm.F_MODE] == fddm.PENDING and fst[fddm.F_STAT] >= 1.0


def test_after_loss_stages_find_the_drag_of_a_steady_spin_and_the_yaw_inertia():
    kr_true = 1.5 * KR
    r, r_dot, tau_r = 5.0, 0.0, kr_true * 5.0       # steady spin: the yaw torque holds tau_r = kr r
    kr_est = KR
    for _ in range(int(20.0 / DT)):
        kr_est = drag_step(kr_est, 1.0, tau_r, r, r_dot, PRM, DT)
    assert kr_est == pytest.approx(kr_true, rel=1e-3)
    assert drag_step(KR, 1.0, tau_r, 0.5, r_dot, PRM, DT) == KR        # not spinning: held
    # the yaw-axis fit on a spin-up of a vehicle 30 % heavier in inertia than the model:
    # Izz r' = tau - kr r
    izz_true = 1.3 * IZZ
    yeff = guarded(E_AX)
    yaw_fit_reset(yeff, IZZ, KR)
    iscale, r = 1.0, 0.0
    for k in range(int(4.0 / DT)):
        tau = 0.02 * (1.0 + 0.5 * math.sin(3.0 * k * DT))
        r_dot = (tau - KR * r) / izz_true
        iscale = yaw_fit_step(yeff, iscale, tau, r, r_dot, k * DT, PRM, DT)
        r += r_dot * DT
        if k * DT < PRM[pp.I_FT_YEFF_T]:
            assert iscale == 1.0                                            # not before FT_YEFF_T
    assert iscale == pytest.approx(1.3, rel=0.02)
    assert np.all(np.isfinite(yeff[:E_AX])) and untouched(yeff, E_AX)


def test_fault_free_law_stages_and_allocation_give_finite_commands():
    meas = hover_meas()
    meas[0] = 0.2; meas[6] = 0.03
    ref = np.zeros(9); ref[2] = 2.5
    outv = guarded(ff.OUTER_N); eul_cmd = guarded(9); tmp = guarded(ff.ATT_WORK_N)
    cf = guarded(ff.CF_N); cmd = guarded(4)
    ff.command_filter_reset(cf, 0.03, 0.0)
    ff.outer_loop(meas[0:3], meas[3:6], ref, np.zeros(3), np.zeros(3), 0.0, PRM, outv)
    ff.command_filter(cf, outv[0], outv[1], 0.0, PRM[pp.I_NT_CMD_WN], DT, eul_cmd)
    ff.inner_loop(meas[6:9], meas[9:12], eul_cmd, np.zeros(3), INERTIA, outv[2], PRM, tmp, cmd)
    assert np.all(np.isfinite(cmd[:4])) and np.all(np.isfinite(eul_cmd[:9]))
    assert outv[1] < 0.0                     # +x error: pitch to lean the thrust toward -x
    assert cmd[1] < 0.0                      # and the roll of 0.03 rad is torqued back
    f = np.zeros(4); alloc = guarded(ALLOC4_WORK_N)
    fmax = B * PRM[md.I_WMAX] ** 2
    allocate4(cmd[0], cmd[1], cmd[2], cmd[3], ARM, PRM[md.I_D], 0.0, fmax, f, alloc)
    assert np.all((f >= 0.0) & (f <= fmax))
    for a, n in ((outv, ff.OUTER_N), (eul_cmd, 9), (tmp, ff.ATT_WORK_N), (cf, ff.CF_N), (cmd, 4),
                 (alloc, ALLOC4_WORK_N)):
        assert untouched(a, n)


def test_integrator_stage_clamps_and_is_zero_on_the_ground():
    int_e = guarded(3)
    int_e[:3] = 0.0
    pos = np.array([3.0, -3.0, 0.0]); ref = np.zeros(9)
    for _ in range(int(2.0 / DT)):
        ff.integrate_error(int_e, pos, ref, True, DT)
    np.testing.assert_allclose(int_e[:3], [ff.INT_LIM, -ff.INT_LIM, 0.0])
    ff.integrate_error(int_e, pos, ref, False, DT)
    assert np.all(int_e[:3] == 0.0) and untouched(int_e, 3)


@pytest.mark.parametrize("law", [0, 2, 3], ids=["ism", "linear", "ntsmc"])
@pytest.mark.parametrize("lost", [1, 2, 3, 4])
def test_fault_tolerant_law_stages_give_finite_commands(lost, law):
    prm = PRM.copy(); prm[pp.I_CTL_FT_LAW] = law
    meas = hover_meas()
    meas[11] = 4.0 if lost in (2, 4) else -4.0       # spinning the way the pair drives it
    ref = np.zeros(9); ref[2] = 2.5
    n_prev, n_dot, g_slow = np.zeros(3), np.zeros(3), np.zeros(2)
    kcache = guarded(ftl.K_CACHE_N); kcache[:ftl.K_CACHE_N] = 0.0
    ftl.kcache_clear(kcache)
    t_vec, g_eq, work = guarded(3), guarded(2), guarded(ftl.FT_INNER_WORK_N)
    work_nt, ism, tel = guarded(ftn.NTSMC_WORK_N), guarded(fti.ISM_N), guarded(ftn.NTSMC_TEL_N)
    rot_tel = guarded(1)
    ism[:fti.ISM_N] = 0.0                              # the state as the switch leaves it
    int_e = np.zeros(3)
    for k in range(50):
        uf, tau, f_idle, a_su = ft_step(meas[0:3], meas[3:6], meas[6:9], meas[9:12], ref, int_e, np.zeros(3),
                                  np.zeros(3), lost, 5.0 + k * DT, 0.0, n_prev, n_dot, g_slow, KR, 1.0,
                                  kcache, prm, DT, t_vec, g_eq, work, work_nt, ism, tel, np.zeros(ROT_N),
                                  np.zeros(3), rot_tel)
        assert all(math.isfinite(v) for v in (uf, tau, f_idle, a_su))
    assert uf == pytest.approx(PRM[md.I_M] * PRM[md.I_G], rel=0.05)      # hover thrust
    if law != 3:
        assert np.all(np.isfinite(kcache[:ftl.K_CACHE_N])) and kcache[6] == KR
    assert np.all(np.isfinite(tel[:ftn.NTSMC_TEL_N]))
    assert rot_tel[0] == 0.0        # a spin of 4 rad/s is below the fade of the turn (FT_ROT_R)
    for a, n in ((kcache, ftl.K_CACHE_N), (t_vec, 3), (g_eq, 2), (work, ftl.FT_INNER_WORK_N),
                 (work_nt, ftn.NTSMC_WORK_N), (tel, ftn.NTSMC_TEL_N), (rot_tel, 1)):
        assert untouched(a, n)
    assert untouched(ism, fti.ISM_N) and (law == 0 or np.all(ism[:fti.ISM_N] == 0.0))
    # the paper's law on the same state
    eul_cmd = np.zeros(9); z_ref = guarded(3); out = guarded(4)
    paper_ft_step(meas[0:3], meas[3:6], meas[6:9], meas[9:12], ref, eul_cmd, np.zeros(3), lost, PRM,
                  z_ref, out)
    assert np.all(np.isfinite(out[:4])) and untouched(out, 4) and untouched(z_ref, 3)


# ------------------------------------------------------------------ borrowed views
def test_a_borrowed_view_is_the_same_memory_and_refuses_what_is_not_contiguous():
    from numba import njit
    from numba.core.errors import TypingError

    @njit
    def write_through(a, i, j, v):
        b = borrow(a)
        b[i, j] = v
        return b.shape[0], b.shape[1], b[i, j]

    a = np.zeros((12, 3))
    assert write_through(a, 4, 2, 7.5) == (12, 3, 7.5) and a[4, 2] == 7.5
    with pytest.raises(TypingError, match="C-contiguous"):
        write_through(np.zeros((12, 6))[:, ::2], 0, 0, 1.0)
