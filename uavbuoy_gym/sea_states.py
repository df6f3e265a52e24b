"""Named irregular sea states for the WMO sea-state codes 0-5.

Significant wave heights: WMO Manual on Codes (WMO-No. 306), code table 3700 "State of the
sea" (also Price & Bishop, *Probabilistic Theory of Ship Dynamics*, 1974): 0 calm (glassy) 0 m,
1 calm (rippled) 0-0.1 m, 2 smooth (wavelets) 0.1-0.5 m, 3 slight 0.5-1.25 m, 4 moderate
1.25-2.5 m, 5 rough 2.5-4 m. ``hs_nominal`` is the middle of the range.

Peak periods:

* codes 2-5: the open-ocean (annual North Atlantic) modal-period range and most probable modal
  period per sea state of NATO STANAG 4194 (1983) / Bales, Lee & Voelker, "Standardized wave
  and wind environments for NATO operational areas", DTNSRDC/SPD-0919-01 (1981), as tabulated
  by Lee & Bales, "Environmental data for design of marine vehicles" (1984) and reproduced in
  e.g. Fossen, *Handbook of Marine Craft Hydrodynamics and Motion Control* (2011). These are
  open-ocean statistics, swell included, so the small codes have long periods
  (T_p / sqrt(H_s) of 8-14 s/m^0.5 at codes 2-3, far above a pure wind sea's 3.6-5).
* codes 0-1: that table gives no period. Code 1 uses a fully developed wind sea
  (Pierson-Moskowitz): T_p = 2 pi (5 / (4 beta))^(1/4) U / g with H_s = 2 sqrt(alpha / beta)
  U^2 / g, alpha = 0.0081, beta = 0.74, i.e. T_p = 5.00 sqrt(H_s) (s, H_s in m), the upper end
  of DNV-RP-C205's (3.5.5) wind-sea band 3.6 sqrt(H_s) <= T_p <= 5 sqrt(H_s), which gives the
  range at ``hs_nominal``. Code 0 has no waves (H_s = 0, zero-amplitude components); its period
  only places those components and copies code 1.

So ``tp_nominal`` jumps from 1.1 s (code 1, local ripples) to 7.5 s (code 2, open ocean):
the sources describe different seas. For a pure wind sea at any code pass
``tp=SEA_STATES[code].tp_wind_sea`` to :func:`preset`.
"""

from __future__ import annotations

import math
import numbers
from typing import Literal

from pydantic import model_validator
from pydantic.dataclasses import dataclass

from uavbuoy_gym.params import STRICT, NonNegative, Positive
from uavbuoy_gym.spectra import IrregularSea

__all__ = ["SEA_STATES", "SeaStateCode", "fully_developed_tp", "preset"]

_PM_ALPHA = 0.0081  # Phillips constant of Pierson & Moskowitz (1964) (-)
_PM_BETA = 0.74  # Pierson & Moskowitz (1964) (-)


def fully_developed_tp(hs: float, gravity: float = 9.81) -> float:
    """Peak period of a fully developed Pierson-Moskowitz sea of height ``hs`` (s).

    From S = alpha g^2 omega^-5 exp(-beta (g / (U omega))^4) (Pierson & Moskowitz 1964, U the
    wind at 19.5 m): H_s = 2 sqrt(alpha / beta) U^2 / g and omega_p = (4 beta / 5)^(1/4) g / U,
    so T_p = 2 pi (5 / (4 beta))^(1/4) sqrt(H_s / (2 g sqrt(alpha / beta))) = 5.00 sqrt(H_s).

    Args:
        hs: significant wave height (m), >= 0. gravity: g (m/s^2).
    """
    if hs < 0.0:
        raise ValueError(f"hs: must be >= 0 m, got {hs}")
    wind = math.sqrt(hs * gravity / (2.0 * math.sqrt(_PM_ALPHA / _PM_BETA)))  # U_19.5 (m/s)
    return 2.0 * math.pi * (5.0 / (4.0 * _PM_BETA)) ** 0.25 * wind / gravity


@dataclass(frozen=True, config=STRICT)
class SeaStateCode:
    """One row of the sea-state table."""

    code: int  # WMO sea-state code (-)
    name: str  # WMO description
    hs_range: tuple[NonNegative, NonNegative]  # significant wave height range (m)
    hs_nominal: NonNegative  # middle of hs_range (m)
    tp_range: tuple[Positive, Positive]  # peak (modal) period range (s)
    tp_nominal: Positive  # most probable peak period (s)
    tp_source: Literal["stanag4194", "pierson_moskowitz"]  # where the periods come from

    @model_validator(mode="after")
    def _consistent(self) -> SeaStateCode:
        lo, hi = self.hs_range
        if not lo <= self.hs_nominal <= hi:
            raise ValueError(f"hs_nominal {self.hs_nominal} outside hs_range {self.hs_range}")
        lo, hi = self.tp_range
        if not lo <= self.tp_nominal <= hi:
            raise ValueError(f"tp_nominal {self.tp_nominal} outside tp_range {self.tp_range}")
        return self

    @property
    def tp_wind_sea(self) -> float:
        """Peak period of a fully developed wind sea at ``hs_nominal``, 5.00 sqrt(H_s) (s)."""
        return fully_developed_tp(self.hs_nominal)


def _rows() -> dict[int, SeaStateCode]:
    hs1 = 0.05
    tp1 = fully_developed_tp(hs1)  # 1.12 s
    tp1_range = (3.6 / 5.0 * tp1, tp1)  # DNV-RP-C205 wind-sea band at hs1: 0.80..1.12 s
    pm = "pierson_moskowitz"
    nato = "stanag4194"
    return {
        row.code: row
        for row in (
            SeaStateCode(0, "calm (glassy)", (0.0, 0.0), 0.0, tp1_range, tp1, pm),
            SeaStateCode(1, "calm (rippled)", (0.0, 0.1), hs1, tp1_range, tp1, pm),
            SeaStateCode(2, "smooth (wavelets)", (0.1, 0.5), 0.3, (3.3, 12.8), 7.5, nato),
            SeaStateCode(3, "slight", (0.5, 1.25), 0.875, (5.0, 14.8), 7.5, nato),
            SeaStateCode(4, "moderate", (1.25, 2.5), 1.875, (6.1, 15.2), 8.8, nato),
            SeaStateCode(5, "rough", (2.5, 4.0), 3.25, (8.3, 15.5), 9.7, nato),
        )
    }


#: The sea-state table, by WMO code.
SEA_STATES: dict[int, SeaStateCode] = _rows()


def preset(
    code: int,
    spectrum: Literal["pierson_moskowitz", "jonswap"] = "jonswap",
    **overrides: object,
) -> IrregularSea:
    """The :class:`~uavbuoy_gym.spectra.IrregularSea` of a sea-state code.

    H_s = ``hs_nominal`` and T_p = ``tp_nominal`` of :data:`SEA_STATES`; ``overrides`` replace
    any field of :class:`~uavbuoy_gym.spectra.IrregularSea` (``hs``, ``tp``, ``gamma``,
    ``n_components``, ``direction``, ...). Unknown fields and bad values fail validation.

    Raises:
        ValueError: ``code`` not in :data:`SEA_STATES` (the message lists the allowed codes).
    """
    if isinstance(code, bool) or not isinstance(code, numbers.Integral) or code not in SEA_STATES:
        allowed = ", ".join(str(c) for c in sorted(SEA_STATES))
        raise ValueError(f"code: unknown sea-state code {code!r}; allowed codes: {allowed}")
    row = SEA_STATES[int(code)]
    fields: dict[str, object] = {"hs": row.hs_nominal, "tp": row.tp_nominal}
    fields.update(overrides)
    return IrregularSea(spectrum=spectrum, **fields)  # type: ignore[arg-type]
