"""The authors' exported Simulink traces for case C1 (not shipped with the package).

They are read from ``$UAVBUOY_REFERENCE_DIR`` or, by default, from ``shared/reference`` beside
the repository checkout. Where they are absent, :func:`load_reference` returns ``None`` and the
tests that need them skip.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

ENV_VAR = "UAVBUOY_REFERENCE_DIR"
FILE_NAME = "C1_simulink_traces.npz"

#: our trace column -> (npz signal, column index, factor to SI)
SIGNALS: dict[str, tuple[str, int, float]] = {
    "x_b": ("X_b", 0, 1.0),
    "z_b": ("X_b", 1, 1.0),
    "xdot_b": ("Xdot_b", 0, 1.0),
    "zdot_b": ("Xdot_b", 1, 1.0),
    "x_u": ("X_q", 0, 1.0),
    "z_u": ("X_q", 1, 1.0),
    "alpha": ("alpha", 0, np.pi / 180.0),
    "alpha_dot": ("alpha_dot", 0, 1.0),
    "theta_u": ("theta_q", 0, 1.0),
    "theta_cmd": ("theta_c", 0, 1.0),
    "u1_cmd": ("u_1c", 0, 1.0),
    "u2_cmd": ("u_2c", 0, 1.0),
    "tension": ("T", 0, 1.0),
    "V_bar": ("V_bar", 0, 1.0),
    "V_im": ("V_im", 0, 1.0),
}


def reference_dir() -> Path:
    """Where the traces are looked for."""
    env = os.environ.get(ENV_VAR)
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[1].parent / "shared" / "reference"


def load_reference(controller: str) -> dict[str, np.ndarray] | None:
    """The C1 trace of ``controller`` ("fsvc" or "pid") in SI units, sampled every 10 ms, or
    ``None`` if the file is not there. Keys: ``t`` and the keys of :data:`SIGNALS`."""
    path = reference_dir() / FILE_NAME
    if not path.is_file():
        return None
    with np.load(path) as data:
        out = {"t": np.asarray(data[f"{controller}/t"], dtype=float)}
        for ours, (key, col, factor) in SIGNALS.items():
            out[ours] = np.asarray(data[f"{controller}/{key}"], dtype=float)[:, col] * factor
    return out
