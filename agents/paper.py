"""Published numbers of Kourani & Daher (ICRA 2021), Table II, and where the authors' traces
put them (shared/reference/README.md, spec section 10)."""

from __future__ import annotations

#: Table II as printed: (case, controller) -> metric -> value. V in cm/s, z_u in cm (the
#: paper's "cm/s" for z_u is a units typo), energy in kJ.
TABLE_II: dict[tuple[str, str], dict[str, float]] = {
    ("C1", "pid"): {"V": 20.0, "z_u": 16.1, "energy": 57.2},
    ("C1", "fsvc"): {"V": 1.3, "z_u": 1.8, "energy": 58.1},
    ("C2", "pid"): {"V": 25.6, "z_u": 34.6, "energy": 56.1},
    ("C2", "fsvc"): {"V": 2.0, "z_u": 4.8, "energy": 57.0},
}

#: C1-PID z_u: the paper prints 16.1 cm, the authors' own traces give 16.55 cm (spec 10, 11.18)
TRACE_C1_PID_ZU_CM = 16.55
