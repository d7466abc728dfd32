"""PNG of one in-process flight: position vs reference, attitude, rotor speeds, FDD, estimates."""
from __future__ import annotations

import numpy as np


def plot_run(res, path, *, title: str = "") -> None:
    """res: inproc.RunResult.  Writes a 5-panel PNG to path."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    c = res.column
    t = c("t")
    fig, ax = plt.subplots(5, 1, figsize=(10, 13), sharex=True)
    for k, col in zip("xyz", ("C0", "C1", "C2")):
        ax[0].plot(t, c(f"true_{k}"), col, label=f"{k} true")
        ax[0].plot(t, c(f"ref_{k}"), col, ls="--", lw=1, label=f"{k} ref")
    ax[0].set_ylabel("position [m]")
    ax[0].legend(ncol=6, fontsize=8, loc="upper left")
    ax[1].plot(t, np.degrees(c("true_phi")), label="roll")
    ax[1].plot(t, np.degrees(c("true_theta")), label="pitch")
    ax[1].set_ylabel("attitude [deg]")
    ax1b = ax[1].twinx()
    ax1b.plot(t, c("true_r"), "C3", lw=1, label="yaw rate r")
    ax1b.set_ylabel("yaw rate [rad/s]")
    ax[1].legend(loc="upper left", fontsize=8); ax1b.legend(loc="upper right", fontsize=8)
    for i in range(1, 5):
        ax[2].plot(t, c(f"w{i}"), lw=1, label=f"rotor {i}")
    ax[2].set_ylabel("rotor speed [rad/s]")
    ax[2].legend(ncol=4, fontsize=8, loc="upper left")
    for i in range(1, 5):
        ax[3].plot(t, np.clip(c(f"loe{i}"), -0.5, 1.5), lw=1, label=f"l_{i}")
    lost = c("lost")
    if np.any(lost > 0):
        ts = t[np.argmax(lost > 0)]
        for a in ax:
            a.axvline(ts, color="k", ls=":", lw=1)
        ax[3].text(ts, 1.3, f" switch: rotor {int(lost.max())} at {ts:.3f} s", fontsize=8)
    ax[3].set_ylabel("FDD loss of\neffectiveness [-]")
    ax[3].legend(ncol=4, fontsize=8, loc="upper left")
    for k, col in zip("xy", ("C0", "C1")):
        ax[4].plot(t, c(f"wind_{k}"), col, lw=1.5, label=f"F{k} true")
        ax[4].plot(t, c(f"fnde_{k}"), col, ls="--", lw=1, label=f"F{k} NDE")
    ax[4].set_ylabel("wind force [N]")
    ax[4].set_xlabel("time [s]")
    ax[4].legend(ncol=4, fontsize=8, loc="upper left")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
