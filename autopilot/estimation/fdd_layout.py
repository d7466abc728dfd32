"""The FDD's state layout (``estimation/fdd.py``): its channels, candidates, onset ring, modes
and the offsets of its state vector and work area (float64 arrays, indices only; no code)."""

CH_PER_ROTOR = 3    # a rotor's channels: its roll or pitch axis, yaw, vertical
AXIS_OF = (1, 0, 1, 0)   # roll/pitch channel of rotors 1..4 (mixer of eq. 2: 1, 3 pitch; 2, 4 roll)
WIN_MAX = 16        # onset window capacity (FDD_WIN <= WIN_MAX)
CAND_N = 2 * CH_PER_ROTOR + 3   # one candidate of one rotor: (e_x, e_d) per channel, A, B, C
C_A = 2 * CH_PER_ROTOR          # offsets in a candidate: A = sum rho nu / S, B = sum rho^2 / S,
C_B = C_A + 1                   # C = sum rho rho_u / S on its roll/pitch channel (model error)
C_C = C_A + 2
SLOT_N = 4 * CAND_N + 4         # one onset: the four rotors' candidates, then (E, F) of roll, pitch

# modes
MONITOR = 0
PENDING = 2
CONFIRMED = 3

# layout of the FDD state vector (float64)
F_X = 0                         # 8: per channel (x, d) [rad/s or m/s, per s^2]
F_S = 8                         # 4: innovation variance per channel
F_NS = 12                       # samples in the variance estimate
F_UPREV = 13                    # 4: previous tick's model acceleration per channel
F_GPREV = 17                    # 12: previous tick's signature acceleration, rotor x channel
F_EFF = 29                      # 4: the model's rotor effectiveness (1 - loss it holds)
F_INIT = 33                     # 1 once initialised
F_HEAD = 34                     # ring slot of the newest onset
F_NB = 35                       # live onsets in the ring
F_MODE = 36                     # MONITOR, PENDING, CONFIRMED
F_LOST = 37                     # rotor the FT law flies for (1..4), 0 none
F_CAND = 38                     # locked candidate rotor (1..4), 0 none
F_REPEAT = 39                   # 1 while the pending switch repeats one of the same rotor reverted lately
F_NPOST = 40                    # ticks since the switch
F_APOST = 41                    # confirmation sums over the ticks after the switch
F_BPOST = 42
F_LAM = 43                      # loss estimate of the locked candidate at the switch (its jump)
F_LAMC = 44                     # loss estimate from the data after the switch alone
F_STAT = 45                     # D / FDD_H this tick (0 while not judged)
F_NSW = 46                      # switches so far
F_NREV = 47                     # reverts so far
F_NCONF = 48                    # confirmations so far
F_TSW = 49                      # controller time of the last switch, revert, confirmation [s]
F_TREV = 50
F_TCONF = 51
F_ROTOR = 52                    # rotor of the last switch (1..4), 0 none yet
F_RES = 53                      # 3: torque residual I d [N m] (telemetry)
F_LOE = 56                      # 4: estimated loss of effectiveness l_1..l_4 (telemetry)
F_SENS = 60                     # 4: (e_x, e_d) of the model-error sensitivity, roll and pitch
F_CPOST = 64                    # model-error sums of the confirmation (C, E, F after the switch)
F_EPOST = 65
F_FPOST = 66
F_IPREV = 67                    # 3: the model's inertia on the previous tick [kg m^2]
F_SDPREV = 70                   # the prior sd of the model error on the previous tick
F_GAINPREV = 71                 # the loss estimates' gain on the previous tick
F_LOCK = 72                     # CAND_N: the locked candidate
F_LOCKJ = F_LOCK + CAND_N       # CAND_N: the opposite rotor's candidate of the same onset (a regain)
F_JPOST = F_LOCKJ + CAND_N      # 3: its sums (A, B, C) over the ticks after the switch
F_HELD = F_JPOST + 3            # 4: loss the model held of each rotor lately (F_LOE's fading peak)
F_RING = F_HELD + 4             # WIN_MAX * SLOT_N: the onsets
F_N = F_RING + WIN_MAX * SLOT_N
# work area of detect: alive (4), wrench (4), acceleration (3), rotor thrusts (4), this
# tick's signature (12), its trapezoid (12), innovations (4), their inverse variances (4),
# model accelerations (4), measurements (4), model-error sensitivities (2), per rotor the onset
# of the largest L and the most likely onset (R_N each, R_*)
R_N = 6
R_LMAX, R_OMAX, R_T0ML, R_LML, R_OML, R_LAMML = range(R_N)
FDD_WORK_N = 57 + 4 * R_N
