"""Paper-style plots of the bench experiments (matplotlib, Agg backend).

- :func:`plot_force_response`: magnitude and phase of F_k/F_d, PID only vs full
  controller, with the output-force estimate F_o_est/F_d (paper Fig. 8 and 11 style).
- :func:`plot_tracking`: joint reference and angle, spring force, motor and
  output power over time (paper Fig. 14-16 style).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_force_response(fr, path, names=None):
    """Bode plot of the locked-output force response for each candidate; writes ``path`` (png)."""
    plt = _plt()
    f = fr["freqs"]
    fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(7, 6))
    n = fr["H_pid"].shape[0]
    for j in range(n):
        tag = f" {names[j]}" if names else ""
        for H, style, label in ((fr["H_pid"][j], "-", "PID only"), (fr["H_full"][j], "-", "full controller"),
                                (fr["H_o_full"][j], "--", "F_o estimate (full)")):
            ax1.semilogx(f, 20 * np.log10(np.abs(H)), style, label=label + tag)
            ax2.semilogx(f, np.degrees(np.unwrap(np.angle(H))), style)
    ax1.axhline(-3, color="0.6", lw=0.8)
    ax1.set_ylabel("|F_k / F_d| [dB]")
    ax2.set_ylabel("phase [deg]")
    ax2.set_xlabel("frequency [Hz]")
    ax1.legend(fontsize=8)
    ax1.grid(True, which="both", alpha=0.3)
    ax2.grid(True, which="both", alpha=0.3)
    ax1.set_title("Locked-output force response")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return Path(path)


def plot_tracking(traces, path, title, T=1e-3, j=0):
    """Tracking and power traces of candidate ``j``; writes ``path`` (png)."""
    plt = _plt()
    n_t = next(iter(traces.values())).shape[0]
    t = np.arange(n_t) * T
    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(7, 7))
    if "ref" in traces and "theta" in traces:
        axes[0].plot(t, np.degrees(traces["ref"][:, j]), label="reference")
        axes[0].plot(t, np.degrees(traces["theta"][:, j]), label="joint angle")
        axes[0].set_ylabel("angle [deg]")
        axes[0].legend(fontsize=8)
    if "F_d" in traces:
        axes[1].plot(t, traces["F_d"][:, j], label="F_d")
    if "F_k" in traces:
        axes[1].plot(t, traces["F_k"][:, j], label="F_k (measured)")
    axes[1].set_ylabel("force [N]")
    axes[1].legend(fontsize=8)
    if "P_m" in traces:
        axes[2].plot(t, traces["P_m"][:, j], label="motor power k_t i omega")
    if "P_out" in traces:
        axes[2].plot(t, traces["P_out"][:, j], label="output power tau theta'")
    axes[2].set_ylabel("power [W]")
    axes[2].set_xlabel("time [s]")
    axes[2].legend(fontsize=8)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[0].set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return Path(path)
