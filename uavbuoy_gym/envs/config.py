"""Options of ``uavbuoy/UAVBuoy-v0``, validated like the scenario files: every keyword of
``gymnasium.make`` is a field here, and an unknown one or a bad value is a clear error."""

from __future__ import annotations

import dataclasses
import math
import os
from pathlib import Path
from typing import Any, Literal

from pydantic import TypeAdapter, ValidationError, model_validator
from pydantic.dataclasses import dataclass

from uavbuoy_gym.params import STRICT, NonNegative, Positive
from uavbuoy_gym.scenario import (
    ConfigError,
    Scenario,
    format_validation_error,
    load_scenario,
    read_yaml,
)

__all__ = [
    "EnvConfig",
    "RandomSetpoint",
    "RewardWeights",
    "TensionGuard",
    "TerminationConfig",
    "make_config",
    "resolve_scenario",
]

#: folder of the shipped scenario files (``configs/scenarios`` of the checkout)
SCENARIO_DIR_ENV = "UAVBUOY_SCENARIO_DIR"


def scenario_dir() -> Path:
    """Where scenario names are looked up: ``$UAVBUOY_SCENARIO_DIR`` or the repository's
    ``configs/scenarios``."""
    env = os.environ.get(SCENARIO_DIR_ENV)
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[2] / "configs" / "scenarios"


@dataclass(frozen=True, config=STRICT)
class RewardWeights:
    """Reward r = w_V exp(-(e_V/s_V)^2) + w_z exp(-(e_z/s_z)^2) - w_E u1/(m_u g)
    - w_da |a - a_prev|^2 - w_m (shaping of the constraint margins), and -penalty on
    termination by a constraint."""

    velocity: NonNegative = 1.0  # w_V (-)
    velocity_scale: Positive = 0.25  # s_V (m/s)
    altitude: NonNegative = 0.5  # w_z (-)
    altitude_scale: Positive = 0.5  # s_z (m)
    effort: NonNegative = 0.05  # w_E, per unit of hover thrust (-)
    action_rate: NonNegative = 0.1  # w_da (-)
    margin: NonNegative = 0.5  # w_m (-)
    tension_band: Positive = 5.0  # tension below floor + band is penalised, quadratically (N)
    immersion_band: Positive = 0.1  # immersion ratio below floor + band is penalised (-)
    termination_penalty: NonNegative = 100.0  # subtracted once when a constraint ends the episode


@dataclass(frozen=True, config=STRICT)
class TerminationConfig:
    """Which constraint ends an episode, and at what threshold."""

    tension_floor: float = 0.0  # slack cable when T <= floor (N); the paper's eq. 5 is T > 0
    terminate_on_slack: bool = True
    # buoy hanging: T >= (m_b + m_c) g / sin(alpha) (eq. 6), or immersion below this floor (-)
    hanging_immersion_floor: NonNegative = 0.0
    terminate_on_hanging: bool = True
    immersion_floor: NonNegative = 0.0  # fly-over when V_im / V_b <= floor (eq. 7) (-)
    terminate_on_fly_over: bool = True
    uav_clearance_floor: NonNegative = 0.0  # UAV touches the water below this height (m)
    terminate_on_uav_water: bool = True


@dataclass(frozen=True, config=STRICT)
class RandomSetpoint:
    """Randomised piecewise-constant speed profile drawn at reset."""

    speed_range: tuple[Positive, Positive] = (3.0, 6.0)  # V0 uniform in this range (m/s)
    segment_duration_range: tuple[Positive, Positive] = (10.0, 30.0)  # (s)

    @model_validator(mode="after")
    def _ordered(self) -> RandomSetpoint:
        for name in ("speed_range", "segment_duration_range"):
            lo, hi = getattr(self, name)
            if lo > hi:
                raise ValueError(f"{name}: lower bound {lo} above upper bound {hi}")
        return self


@dataclass(frozen=True, config=STRICT)
class TensionGuard:
    """A safety layer on the commands the env applies while the cable is close to slack (off
    by default; modes with a pitch command: ``thrust_pitch`` and ``residual``).

    While the tension at the UAV is below ``tension`` (T_g), the pitch command is bounded from
    below by a floor linear in T, from -``backward_pitch`` at T_g to +``forward_pitch`` at
    T = 0, and the thrust command by what holds the UAV and the cable up at that pitch,
    ((m_u + m_c) g - k_z e_z - d_z zdot_u) / cos(theta). It acts on the command after the
    residual mode's sum; the action the agent sent is what the observation's previous action and
    the action-rate reward see. ``info["guard_active"]`` says whether it changed a command in
    the step, ``info["n_guard_steps"]`` in how many steps of the episode."""

    enabled: bool = False
    tension: Positive = 5.0  # T_g: the guard acts below this tension at the UAV (N)
    backward_pitch: NonNegative = 0.2  # pitch floor at T = T_g is -this (rad)
    forward_pitch: NonNegative = 0.2  # pitch floor at T = 0 (rad), forward
    altitude_gain: NonNegative = 2.0  # k_z of the thrust floor (N/m)
    altitude_damping: NonNegative = 1.0  # d_z of the thrust floor (N s/m)


@dataclass(frozen=True, config=STRICT)
class EnvConfig:
    """Every option of the env (keywords of ``gymnasium.make``)."""

    scenario: str = "icra2021_c2"  # a scenario name in configs/scenarios, or a YAML path
    profile: Literal["default", "icra2021"] | None = "default"  # None: the scenario's own
    # cable model (ModelOptions.cable): "rigid" (r = l, the paper) or "elastic" (slack-capable,
    # uavbuoy_gym.cable; needs the rk4 integrator); None: the profile's
    cable: Literal["rigid", "elastic"] | None = None
    # ModelOptions.sea_expansion: the elastic cable's stages take a sea of 8 or more
    # components from its moments about each control step (uavbuoy_gym.sea_expansion, within
    # 1.3e-12 of the exact sums); False sums every component at every stage
    sea_expansion: bool = True
    control_frequency: Positive = 50.0  # agent steps per second (Hz)
    episode_duration: Positive | None = 60.0  # (s); None: the scenario's duration
    action_mode: Literal["thrust_pitch", "thrust_torque", "residual"] = "thrust_pitch"
    residual_reference: str = "fsvc"  # reference policy in residual mode
    residual_thrust_range: Positive = 5.0  # |thrust correction| at |a| = 1 (N)
    residual_pitch_range: Positive = 0.1  # |pitch correction| at |a| = 1 (rad)
    thrust_range: tuple[NonNegative, Positive] = (0.0, 80.0)  # thrust command at a = -1, +1 (N)
    pitch_range: Positive = math.pi / 4  # |pitch command| at |a| = 1 (rad)
    torque_range: Positive = 0.8  # |torque command| at |a| = 1 in thrust_torque mode (N m)
    setpoint: Literal["scenario", "random"] = "scenario"
    random_setpoint: RandomSetpoint = RandomSetpoint()
    random_phases: bool = True  # draw wave phases uniformly at reset
    preview_horizons: tuple[Positive, ...] = (0.5, 1.0, 2.0)  # V-bar preview offsets (s)
    observation_clip: Positive = 50.0  # bound of every normalised observation entry (-)
    # append the cable's own force and r - l to the observation (for agents that must see
    # a slack cable; off by default, so that the layout of 30/32 entries stays)
    observe_cable: bool = False
    reward: RewardWeights = RewardWeights()
    termination: TerminationConfig = TerminationConfig()
    tension_guard: TensionGuard = TensionGuard()
    success_max_velocity_error: Positive = 0.25  # is_success needs mean |e_V| below this (m/s)
    render_mode: Literal["rgb_array", "human"] | None = None

    @model_validator(mode="after")
    def _guard_fits(self) -> EnvConfig:
        g = self.tension_guard
        if not g.enabled:
            return self
        if self.action_mode == "thrust_torque":
            raise ValueError("tension_guard: needs a pitch command; action_mode 'thrust_torque' "
                             "has none (allowed: 'thrust_pitch', 'residual')")
        for name in ("backward_pitch", "forward_pitch"):
            if getattr(g, name) > self.pitch_range:
                raise ValueError(f"tension_guard.{name}: {getattr(g, name)} rad is beyond "
                                 f"pitch_range {self.pitch_range} rad")
        return self


def _fields(cls: type) -> list[str]:
    return [f.name for f in dataclasses.fields(cls)]


def make_config(config: str | Path | None = None, **kwargs: Any) -> EnvConfig:
    """An :class:`EnvConfig` from an optional YAML file of options, overridden by keywords."""
    data: dict[str, Any] = {}
    if config is not None:
        path = Path(config)
        loaded = read_yaml(path, "config", str(path))
        if not isinstance(loaded, dict):
            raise ConfigError(f"config: {path} must hold a mapping of env options")
        data.update(loaded)
    data.update(kwargs)
    allowed = _fields(EnvConfig)
    for key in data:
        if key not in allowed:
            raise ConfigError(f"{key}: unknown option of UAVBuoy-v0; allowed: {', '.join(allowed)}")
    try:
        return TypeAdapter(EnvConfig).validate_python(data)
    except ValidationError as exc:
        raise ConfigError(format_validation_error(exc, root=EnvConfig)) from None


def resolve_scenario(cfg: EnvConfig) -> Scenario:
    """The scenario a config names, under the config's physics profile."""
    name = cfg.scenario
    path = Path(name)
    if path.suffix not in (".yaml", ".yml"):
        path = scenario_dir() / f"{name}.yaml"
        if not path.is_file():
            known = sorted(p.stem for p in scenario_dir().glob("*.yaml"))
            raise ConfigError(f"scenario: unknown scenario {name!r}; allowed: {', '.join(known)} "
                              "or a path to a YAML file")
    sc = load_scenario(path)
    if cfg.profile is not None and cfg.profile != sc.profile:
        sc = sc.with_profile(cfg.profile)
    if cfg.cable is not None and cfg.cable != sc.plant.options.cable:
        try:
            sc = dataclasses.replace(sc, plant=sc.plant.with_options(cable=cfg.cable))
        except ValidationError as exc:
            why = "; ".join(e["msg"].removeprefix("Value error, ") for e in exc.errors())
            raise ConfigError(f"cable: {cfg.cable!r} is not possible here: {why}") from None
    if cfg.sea_expansion != sc.plant.options.sea_expansion:
        sc = dataclasses.replace(sc, plant=sc.plant.with_options(sea_expansion=cfg.sea_expansion))
    return sc
