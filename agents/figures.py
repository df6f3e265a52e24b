"""Figures like the paper's Figs. 3-6, with the authors' C1 traces overlaid where they exist."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from agents.reference import load_reference

if TYPE_CHECKING:
    from agents.reproduce import ReproductionRow

COLORS = {"pid": "tab:blue", "fsvc": "tab:red"}
LABELS = {"pid": "PID", "fsvc": "FSVC"}

# figure name -> two panels: (title, y label, signal function, reference signal or None)
_FIGS = {
    "fig3_velocity_altitude": (
        ("V", "V (m/s)", lambda c: c["xdot_b"], "xdot_b"),
        ("z_u", "z_u above MSL (m)", lambda c: c["z_u"] - 10.0, "z_u"),
    ),
    "fig4_alpha_theta": (
        ("alpha", "alpha (deg)", lambda c: np.degrees(c["alpha"]), "alpha"),
        ("theta_u", "theta_u (deg)", lambda c: np.degrees(c["theta_u"]), "theta_u"),
    ),
    "fig5_constraints": (
        ("T", "T (N)", lambda c: c["tension"], "tension"),
        ("V_im/V_b", "V_im / V_b (-)", lambda c: c["immersion_ratio"], None),
    ),
    "fig6_commands": (
        ("u_1", "u_1c (N)", lambda c: c["u1_cmd"], "u1_cmd"),
        ("u_2", "u_2c (N m)", lambda c: c["u2_cmd"], "u2_cmd"),
    ),
}
_REF_TRANSFORM = {
    "z_u": lambda r: r["z_u"] - 10.0,
    "alpha": lambda r: np.degrees(r["alpha"]),
    "theta_u": lambda r: np.degrees(r["theta_u"]),
}


def save_figure(fig: plt.Figure, path: Path, dpi: int = 100) -> Path:
    """Lay ``fig`` out, write it to ``path`` (PNG, creating the folder) and close it."""
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def paper_figures(
    rows: Sequence[ReproductionRow], out_dir: Path, profile: str = "icra2021"
) -> list[Path]:
    """Write Figs. 3-6 (PNG) for ``profile``; returns the paths."""
    refs = {c: load_reference(c) for c in COLORS}
    by = {(r.case, r.controller): r.trace for r in rows if r.profile == profile}
    paths = []
    for name, panels in _FIGS.items():
        fig, axes = plt.subplots(2, 2, figsize=(10, 6), sharex=True)
        for col, case in enumerate(("C1", "C2")):
            for row, (title, ylabel, fn, ref_key) in enumerate(panels):
                ax = axes[row, col]
                for ctrl in ("pid", "fsvc"):
                    tr = by[(case, ctrl)].columns
                    ax.plot(tr["t"], fn(tr), color=COLORS[ctrl], lw=1.0, label=LABELS[ctrl])
                    ref = refs[ctrl]
                    if case == "C1" and ref is not None and ref_key is not None:
                        y = _REF_TRANSFORM.get(ref_key, lambda r, k=ref_key: r[k])(ref)
                        ax.plot(ref["t"][::50], y[::50], ls="none", marker=".", ms=2.0,
                                color="k", label=f"authors' {LABELS[ctrl]}" if row == 0 else None)
                if title == "V":
                    tr = by[(case, "fsvc")].columns
                    ax.plot(tr["t"], tr["V_bar"], color="k", lw=0.8, ls="--", label="V-bar")
                if title == "z_u":
                    tr = by[(case, "fsvc")].columns
                    ax.plot(tr["t"], tr["z_u_ref"] - 10.0, color="k", lw=0.8, ls="--")
                if title == "T":
                    ax.axhspan(ax.get_ylim()[0] if ax.get_ylim()[0] < 0 else -1.0, 0.0,
                               color="red", alpha=0.15, lw=0)
                if title == "V_im/V_b":
                    ax.axhspan(-0.02, 0.0, color="red", alpha=0.15, lw=0)
                    ax.set_ylim(-0.02, 0.4)
                ax.set_ylabel(ylabel)
                ax.grid(alpha=0.3)
                if row == 0:
                    ax.set_title(f"{case} ({profile} profile)")
                if row == 1:
                    ax.set_xlabel("t (s)")
        axes[0, 0].legend(fontsize=7, loc="best")
        paths.append(save_figure(fig, out_dir / f"{name}.png", dpi=110))
    return paths
