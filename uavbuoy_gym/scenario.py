"""Scenarios: sea, setpoint profile, duration, physics profile and initial conditions, read from
YAML and validated through the dataclasses (unknown keys, wrong types and impossible values
fail with the dotted key).

The initial conditions follow the authors' model (spec section 8): the buoy at rest relative to
the water at its design immersion, the cable at alpha_0, the UAV pitched to the authors' trim
guess and holding the matching thrust.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import re
import typing
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import yaml
from pydantic import Discriminator, Field, Tag, TypeAdapter, ValidationError, model_validator
from pydantic.dataclasses import dataclass

from uavbuoy_gym.hydro import steady_surge_damping
from uavbuoy_gym.layout import pack_plant
from uavbuoy_gym.params import STRICT, Finite, NonNegative, PlantParams, Positive, profile
from uavbuoy_gym.plant import buoy_start
from uavbuoy_gym.sea import WAVE_STOKES, Sea, pack_sea
from uavbuoy_gym.setpoint import SpeedProfile, pack_setpoint
from uavbuoy_gym.spectra import IrregularSea, synthesize
from uavbuoy_gym.wind import Wind, pack_wind

__all__ = [
    "ConfigError",
    "InitialConditions",
    "Scenario",
    "load_scenario",
    "max_tow_speed",
    "scenario_from_dict",
]


class ConfigError(ValueError):
    """A configuration file or mapping that cannot be used; the message names the key."""


@dataclass(frozen=True, config=STRICT)
class InitialConditions:
    """State at t = 0 (spec section 8)."""

    x_b: Finite = 0.0  # buoy x (m)
    # buoy centre above the local surface: h_b/2 - h_b/4, the design immersion (m)
    buoy_height_above_surface: Finite = 0.0625
    alpha: Annotated[float, Field(gt=0.0, lt=math.pi / 2)] = math.pi / 4  # alpha_0 (rad)
    alpha_dot: Finite = 0.0  # (rad/s)
    omega_u: Finite = 0.0  # UAV pitch rate (rad/s)
    # theta_u(0) = atan2(V D cos a0, V D sin a0 + m_u g cos a0): the pitch that balances a drag
    # D V along the cable with the weight (the authors' Theta0, V = 5 m/s, D = D_x = 4 N s/m)
    trim_speed: NonNegative = 5.0  # V in Theta0 (m/s)
    trim_damping: NonNegative = 4.0  # D in Theta0 (N s/m)


def _sea_kind(value: Any) -> str:
    if isinstance(value, IrregularSea) or (isinstance(value, dict) and "spectrum" in value):
        return "irregular"
    return "regular"


#: a sea is either regular components (the paper's model) or a spectrum to draw them from
SeaModel = Annotated[
    Annotated[Sea, Tag("regular")] | Annotated[IrregularSea, Tag("irregular")],
    Discriminator(_sea_kind),
]
_SEA_TAGS = ("regular", "irregular")


@dataclass(frozen=True, config=STRICT)
class Scenario:
    """One simulation case."""

    name: str
    description: str = ""
    profile: str = "default"  # physics profile the plant came from
    plant: PlantParams = PlantParams()
    sea: SeaModel = Sea()  # regular components, or an IrregularSea drawn per episode
    setpoint: SpeedProfile = SpeedProfile()
    duration: Positive = 60.0  # (s)
    initial: InitialConditions = InitialConditions()
    # UAV height reference above the mean level; None: z_b(0) - H + l sin(alpha_0) (m)
    altitude_reference: Finite | None = None
    wind: Wind | None = None  # wind at the UAV; with it the UAV's aerodynamic drag acts

    @model_validator(mode="after")
    def _physical(self) -> Scenario:
        vmax = max_tow_speed(self.plant)
        for i, v in enumerate(self.setpoint.speeds):
            if v > vmax:
                raise ValueError(
                    f"setpoint.speeds.{i}: {v} m/s is beyond what the thrust limit can tow "
                    f"(allowed: 0 to {vmax:.2f} m/s for thrust_max = "
                    f"{self.plant.actuators.thrust_max} N)"
                )
        if self.duration < self.plant.options.dt:
            raise ValueError(
                f"duration ({self.duration} s) is shorter than one physics step "
                f"({self.plant.options.dt} s)"
            )
        return self

    # --- derived quantities ----------------------------------------------------------
    @property
    def irregular(self) -> bool:
        """Whether the sea is a spectrum that each run draws its components from."""
        return isinstance(self.sea, IrregularSea)

    @property
    def n_components(self) -> int:
        """Wave components of every realisation."""
        return self.sea.n_components if self.irregular else len(self.sea.components)

    def realize(self, rng: np.random.Generator) -> Scenario:
        """This scenario with an irregular sea replaced by components drawn from ``rng``
        (:func:`uavbuoy_gym.spectra.synthesize`); a regular one is returned as it is."""
        if not self.irregular:
            return self
        # a shallow copy with the sea swapped: re-validating the whole scenario is not needed
        out = copy.copy(self)
        object.__setattr__(out, "sea", synthesize(self.sea, rng))
        return out

    def _regular_sea(self) -> Sea:
        if self.irregular:
            raise ValueError(f"scenario {self.name!r} has an irregular sea: realize(rng) it first")
        return self.sea

    @property
    def n_steps(self) -> int:
        """Physics steps in the run."""
        return round(self.duration / self.plant.options.dt)

    def packed_sea(self) -> np.ndarray:
        """The sea for the kernels."""
        return pack_sea(self._regular_sea(), self.plant.water.gravity,
                        self.plant.options.stokes_drift_height)

    def stokes_drift(self) -> np.ndarray:
        """Per-component Stokes drift (m/s)."""
        return self.packed_sea()[:, WAVE_STOKES]

    # The methods below take the sea as packed_sea() gives it and the buoy's start as
    # initial_buoy() gives it, or compute them themselves: an env computes both once per
    # episode and hands them on.

    def setpoint_offsets(self, waves: np.ndarray | None = None) -> tuple[float, float]:
        """(water velocity removed before the reference filter, velocity added after) (m/s).

        The model removes the current and all Stokes drift and adds back the current and the
        first component's drift only (spec 3.1) under ``setpoint_drops_second_stokes``.
        """
        drift = (self.packed_sea() if waves is None else waves)[:, WAVE_STOKES]
        removed = self.sea.current + float(drift.sum())
        if self.plant.options.setpoint_drops_second_stokes:
            added = self.sea.current + (float(drift[0]) if len(drift) else 0.0)
        else:
            added = removed
        return removed, added

    def packed_plant(self) -> np.ndarray:
        """The plant parameter vector with this scenario's wind."""
        v = pack_plant(self.plant)
        pack_wind(self.wind, v)
        return v

    def packed_setpoint(self, waves: np.ndarray | None = None, buoy: tuple | None = None
                        ) -> tuple[np.ndarray, float, float]:
        """The velocity reference in kernel form (:func:`uavbuoy_gym.setpoint.pack_setpoint`)."""
        waves = self.packed_sea() if waves is None else waves
        removed, added = self.setpoint_offsets(waves)
        start = None
        if self.plant.options.setpoint_starts_at_buoy_velocity:
            start = (self.initial_buoy(waves) if buoy is None else buoy)[1][0]
        return pack_setpoint(self.setpoint, removed, added, start)

    def initial_buoy(self, waves: np.ndarray | None = None
                     ) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        """``(q0, q0_dot)``: buoy on the surface at rest relative to the water (spec 8)."""
        waves = self.packed_sea() if waves is None else waves
        ic = self.initial
        z_b, vx, vz = buoy_start(waves, self.sea.current, ic.x_b, self.plant.water.mean_level,
                                 ic.buoy_height_above_surface)
        return (ic.x_b, z_b, ic.alpha), (vx, vz, ic.alpha_dot)

    def initial_pitch_and_thrust(self) -> tuple[float, float]:
        """(theta_u(0) in rad, the thrust W_0 = m_u g / cos theta_u(0) in N)."""
        ic = self.initial
        p = self.plant
        w = p.uav.mass * p.water.gravity
        drag = ic.trim_speed * ic.trim_damping
        ca = math.cos(ic.alpha)
        theta = math.atan2(drag * ca, drag * math.sin(ic.alpha) + w * ca)
        return theta, w / math.cos(theta)

    def altitude_ref(self, buoy: tuple | None = None) -> float:
        """UAV height reference above the mean level (m)."""
        if self.altitude_reference is not None:
            return self.altitude_reference
        (_, z_b, al), _ = self.initial_buoy() if buoy is None else buoy
        # the model: zu_bar = X0_b(2) + l sin(45 deg), with X0_b(2) the absolute buoy height
        return (z_b + self.plant.cable.length * math.sin(al)) - self.plant.water.mean_level

    def with_profile(self, name: str) -> Scenario:
        """The same case under another physics profile (the plant overrides are kept only
        for Table I values, not for the profile switches)."""
        base = profile(name)
        plant = dataclasses.replace(self.plant, options=base.options)
        return dataclasses.replace(self, profile=name, plant=plant)


def max_tow_speed(plant: PlantParams) -> float:
    """Highest speed whose steady water drag the thrust limit can overcome (m/s).

    Drag at design immersion (the hydrostatic draft m_b / (rho l_b h_b)) with the plant's
    skin friction: F(V) = D(V) V = thrust_max (:func:`uavbuoy_gym.hydro.steady_surge_damping`).
    """
    return increasing_root(lambda v: steady_surge_damping(v, plant) * v,
                           plant.actuators.thrust_max)


def increasing_root(f: typing.Callable[[float], float], target: float,
                    limit: float = 1e3) -> float:
    """The x >= 0 where the increasing ``f`` reaches ``target``, by bisection (60 halvings):
    0 if f(0) is already there, inf beyond ``limit``."""
    if f(0.0) >= target:
        return 0.0
    lo, hi = 0.0, 1.0
    while f(hi) < target:
        hi *= 2.0
        if hi > limit:
            return math.inf
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if f(mid) < target else (lo, mid)
    return lo


# ----------------------------------------------------------------------------------------
# loading

def _merge(base: dict[str, Any], over: dict[str, Any], path: str) -> dict[str, Any]:
    out = dict(base)
    for key, value in over.items():
        where = f"{path}.{key}" if path else key
        if key not in base:
            allowed = ", ".join(sorted(base))
            raise ConfigError(f"{where}: unknown key; allowed: {allowed}")
        if isinstance(base[key], dict) and isinstance(value, dict):
            out[key] = _merge(base[key], value, where)
        else:
            out[key] = value
    return out


def _dataclass_in(tp: Any) -> type | None:
    """The dataclass inside a type hint (through Optional, tuple[...], Annotated)."""
    if dataclasses.is_dataclass(tp):
        return tp
    for arg in typing.get_args(tp):
        found = _dataclass_in(arg)
        if found is not None:
            return found
    return None


def _allowed_keys(root: type | None, loc: tuple[Any, ...]) -> list[str]:
    """Field names of the dataclass that holds the key at ``loc`` under ``root``."""
    cls = root
    for part in loc[:-1]:
        if cls is None:
            return []
        if isinstance(part, int):
            continue
        hints = typing.get_type_hints(cls, include_extras=True)
        cls = _dataclass_in(hints.get(part))
    if loc and loc[0] == "sea" and len(loc) == 2:
        return [f.name for f in dataclasses.fields(Sea)] + ["or, for an irregular sea:"] + \
            [f.name for f in dataclasses.fields(IrregularSea)]
    return [f.name for f in dataclasses.fields(cls)] if cls is not None else []


_UNKNOWN_KEY_ERRORS = ("extra_forbidden", "unexpected_keyword_argument")


def format_validation_error(
    err: ValidationError, prefix: str = "", root: type | None = None
) -> str:
    """One line per problem: the dotted key, what is wrong, the offending value, and for an
    unknown key the keys allowed there (``root`` is the validated dataclass)."""
    lines = []
    for e in err.errors(include_url=False):
        parts = tuple(x for x in e["loc"]
                      if not str(x).startswith("function-") and x not in _SEA_TAGS)
        loc = ".".join(str(x) for x in parts)
        key = ".".join(x for x in (prefix, loc) if x) or "(top level)"
        msg = e["msg"].removeprefix("Value error, ")
        shown = f" (got {e['input']!r})"
        if e["type"] in _UNKNOWN_KEY_ERRORS:
            allowed = _allowed_keys(root, parts)
            msg = "unknown key" + (f"; allowed: {', '.join(allowed)}" if allowed else "")
            shown = ""
        elif e["type"] == "value_error":
            shown = ""
            # a validator that names a nested key ("buoy.mass: ...") extends the location
            named = re.match(r"([A-Za-z_][\w.]*): (.*)", msg)
            if named:
                sub_key, msg = named.groups()
                key = sub_key if key == "(top level)" else f"{key}.{sub_key}"
        lines.append(f"{key}: {msg}{shown}")
    return "; ".join(lines)


def scenario_from_dict(data: dict[str, Any], source: str = "scenario") -> Scenario:
    """Validate a scenario mapping (the YAML's shape) into a :class:`Scenario`."""
    if not isinstance(data, dict):
        raise ConfigError(
            f"{source}: expected a mapping at the top level, got {type(data).__name__}"
        )
    data = dict(data)
    unknown = set(data) - {f.name for f in dataclasses.fields(Scenario)}
    if unknown:
        allowed = ", ".join(f.name for f in dataclasses.fields(Scenario))
        raise ConfigError(f"{source}: {sorted(unknown)[0]}: unknown key; allowed: {allowed}")
    prof = data.get("profile", "default")
    try:
        base = profile(prof)
    except ValueError as exc:
        raise ConfigError(f"{source}: profile: {exc}") from None
    overrides = data.pop("plant", None) or {}
    if not isinstance(overrides, dict):
        raise ConfigError(f"{source}: plant: expected a mapping, got {type(overrides).__name__}")
    try:
        plant_dict = _merge(dataclasses.asdict(base), overrides, "plant")
    except ConfigError as exc:
        raise ConfigError(f"{source}: {exc}") from None
    data["plant"] = plant_dict
    try:
        return TypeAdapter(Scenario).validate_python(data)
    except ValidationError as exc:
        raise ConfigError(f"{source}: {format_validation_error(exc, root=Scenario)}") from None


def read_yaml(path: str | Path, prefix: str, what: str) -> Any:
    """The parsed content of a YAML file; a file that cannot be read or parsed is a
    one-line :class:`ConfigError`: ``"<prefix>: cannot read <what> (reason)"`` or
    ``"<prefix>: <what> is not valid YAML (parser message)"``."""
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise ConfigError(f"{prefix}: cannot read {what} ({exc.strerror})") from None
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{prefix}: {what} is not valid YAML "
                          f"({' '.join(str(exc).split())})") from None


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario YAML file."""
    return scenario_from_dict(read_yaml(path, str(path), "scenario file"), str(path))
