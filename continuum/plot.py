"""PNG of a continuum solution's profiles (velocity, solids fraction, temperature, stresses, heat flux)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from .solver import ChuteSolution  # noqa: E402


def plot_solution(sol: ChuteSolution, path: str, title: str) -> None:
    top = sol.surface_height + 3.0 if sol.surface_height == sol.surface_height else sol.y[-1]
    sel = sol.y <= top
    panels = [("vx", sol.vx), ("nu", sol.nu), ("T", sol.T), ("P, -tau_xy", None), ("q_y", sol.q_y),
              ("Gamma", sol.Gamma)]
    fig, axes = plt.subplots(1, len(panels), figsize=(16, 4.5), sharey=True)
    for ax, (name, data) in zip(axes, panels):
        if data is None:
            ax.plot(sol.P[sel], sol.y[sel], label="P")
            ax.plot(-sol.tau_xy[sel], sol.y[sel], label="-tau_xy")
            ax.legend()
        else:
            ax.plot(data[sel], sol.y[sel])
        ax.set_xlabel(name)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("y (d)")
    fig.suptitle(f"{title}: {sol.branch} branch, residual {sol.residual:.1e}")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
