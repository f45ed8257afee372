"""PNG plots of a run, laid out like the paper's figures 2-7.

Seven panels against time: altitude (command and filtered demand overlaid), airspeed (same),
flight-path angle, angle of attack (true vs estimated when an observer is in the loop), pitch
rate, elevator and throttle. Matplotlib with the Agg backend (no display needed).
"""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def plot_run(hist: dict[str, np.ndarray], title: str, path: str | Path, observer: bool = False) -> Path:
    t = hist["t_s"]
    fig, axes = plt.subplots(4, 2, figsize=(11, 11), sharex=True)
    ax = axes.ravel()
    ax[0].plot(t, hist["h_ft"], "b", label="h")
    if "h_cmd_ft" in hist:
        ax[0].plot(t, hist["h_cmd_ft"], "k:", label="h command")
        ax[0].plot(t, hist["h_filt_ft"], "r--", label="h_d (filtered)")
    ax[0].set_ylabel("altitude [ft]")
    ax[1].plot(t, hist["V_fps"], "b", label="V")
    if "V_cmd_fps" in hist:
        ax[1].plot(t, hist["V_cmd_fps"], "k:", label="V command")
        ax[1].plot(t, hist["V_filt_fps"], "r--", label="V_d (filtered)")
    ax[1].set_ylabel("airspeed [ft/s]")
    ax[2].plot(t, np.degrees(hist["gamma_rad"]), "b", label="gamma")
    if "gamma_d_rad" in hist:
        ax[2].plot(t, np.degrees(hist["gamma_d_rad"]), "r--", label="gamma_d, eq (24)")
    if observer and "gamma_est_rad" in hist:
        ax[2].plot(t, np.degrees(hist["gamma_est_rad"]), "g-.", label="gamma estimate")
    ax[2].set_ylabel("flight-path angle [deg]")
    ax[3].plot(t, np.degrees(hist["alpha_rad"]), "b", label="alpha")
    if observer and "alpha_est_rad" in hist:
        ax[3].plot(t, np.degrees(hist["alpha_est_rad"]), "g-.", label="alpha estimate")
    ax[3].set_ylabel("angle of attack [deg]")
    ax[4].plot(t, np.degrees(hist["q_radps"]), "b")
    ax[4].set_ylabel("pitch rate [deg/s]")
    ax[5].plot(t, np.degrees(hist["elevator_rad"]), "b")
    ax[5].set_ylabel("elevator [deg]")
    ax[6].plot(t, hist["throttle"], "b", label="throttle command")
    if "beta" in hist:
        ax[6].plot(t, hist["beta"], "c--", label="throttle (engine)")
    ax[6].set_ylabel("throttle [-]")
    if observer and "gamma_est_rad" in hist:
        ax[7].plot(t, np.degrees(hist["gamma_rad"] - hist["gamma_est_rad"]), "g", label="gamma error")
        ax[7].plot(t, np.degrees(hist["alpha_rad"] - hist["alpha_est_rad"]), "m", label="alpha error")
        ax[7].set_ylabel("truth - estimate [deg]")
    elif "S1" in hist:
        ax[7].plot(t, hist["S1"], label="S1 [rad]")
        ax[7].plot(t, hist["S2"], label="S2 [rad]")
        ax[7].plot(t, hist["S3"], label="S3 [rad/s]")
        ax[7].set_ylabel("DSC surface errors")
    return finish_figure(fig, axes, title, path, dpi=90)


def finish_figure(fig, axes, title: str, path: str | Path, dpi: int = 90) -> Path:
    """Grid and legends on every panel, time labels on the bottom row, title, save, close."""
    for a in axes.ravel():
        a.grid(True, alpha=0.3)
        if a.get_legend_handles_labels()[0]:
            a.legend(fontsize=7, loc="best")
    for a in axes[-1]:
        a.set_xlabel("time [s]")
    fig.suptitle(title)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path
