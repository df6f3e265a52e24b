"""What the single env and the vector env share: the resolved options, the observation layout,
the kernels' config vector, and how an episode is drawn and written into a workspace row."""

from __future__ import annotations

import copy
import math
from typing import Any

import numpy as np
from gymnasium import spaces

from uavbuoy_gym.attitude import PitchLoopGains
from uavbuoy_gym.envs import core
from uavbuoy_gym.envs.config import EnvConfig, resolve_scenario
from uavbuoy_gym.envs.observation import observation_entries
from uavbuoy_gym.feasibility import feasible_speed_range
from uavbuoy_gym.plant import initial_lag_output
from uavbuoy_gym.scenario import ConfigError, Scenario
from uavbuoy_gym.sea import WAVE_PHASE, Sea, WaveComponent
from uavbuoy_gym.setpoint import SpeedProfile

__all__ = ["EnvModel"]


class EnvModel:
    """The fixed part of ``UAVBuoy-v0`` for one :class:`EnvConfig`."""

    def __init__(self, cfg: EnvConfig) -> None:
        self.config = cfg
        self.scenario: Scenario = resolve_scenario(cfg)
        dt = self.scenario.plant.options.dt
        n_sub = round(1.0 / (cfg.control_frequency * dt))
        if n_sub < 1 or abs(n_sub * dt * cfg.control_frequency - 1.0) > 1e-9:
            raise ConfigError(
                f"control_frequency: {cfg.control_frequency} Hz is not the physics rate "
                f"{1 / dt:g} Hz divided by a whole number (e.g. 50, 100, 250, 500)"
            )
        self.physics_dt = dt
        self.n_substeps = n_sub
        self.control_dt = n_sub * dt
        self.episode_duration = cfg.episode_duration or self.scenario.duration
        self.max_steps = round(self.episode_duration / self.control_dt)
        self.residual = cfg.action_mode == "residual"
        self.entries = observation_entries(cfg.preview_horizons, self.residual,
                                           cfg.observe_cable)
        self.observation_index = {e.name: i for i, e in enumerate(self.entries)}
        self.observation_scales = np.array([e.scale for e in self.entries])
        self.n_obs = len(self.entries)
        self.observation_space = spaces.Box(-cfg.observation_clip, cfg.observation_clip,
                                            (self.n_obs,), np.float64)
        self.action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        seg_cap = math.ceil(self.episode_duration / cfg.random_setpoint.segment_duration_range[0])
        self.n_seg = max(len(self.scenario.setpoint.times), seg_cap + 1)
        self.cfg_vec = self._pack_config()
        self.cfg_vec[core.E_NSEG] = self.n_seg
        self.random_speed_range = self._random_speed_range()
        # the initial pitch and thrust of every episode, whatever it draws: once here
        self._pitch_thrust = self.scenario.initial_pitch_and_thrust()
        # the sea whose packed form every episode's is but for its phase column (restart_row):
        # a regular sea's own; an equal-energy irregular sea draws nothing but its phases
        # either (spectra.synthesize), so any realisation's (its 32 WaveComponent and Sea
        # validations took about 130 of a restart's 170 us); one that draws its frequencies
        # has none
        if not self.scenario.irregular:
            phased = self.scenario
        elif cfg.random_phases and self.scenario.sea.discretisation == "equal_energy":
            phased = self.scenario.realize(np.random.default_rng(0))
        else:
            phased = None
        packed = None if phased is None else phased.packed_sea()
        if packed is not None:
            packed.flags.writeable = False
        self._phased_sea: np.ndarray | None = None
        if cfg.random_phases and packed is not None and self.scenario.n_components:
            self._phased_sea = packed
        # its start vector and the scenario's setpoint arrays (core.start_row): every episode
        # whose sea differs from it in its phases only, or not at all, starts from them, the
        # phases not changing the Stokes drift the setpoint removes
        self._start = None if packed is None else self.start_vector(phased, packed)
        self._setpoint_arrays = self._profile_arrays(self.scenario.setpoint)

    def _random_speed_range(self) -> tuple[float, float]:
        """``random_setpoint.speed_range`` cut to the speeds the sea state allows with the
        configured tension floor (:func:`uavbuoy_gym.feasibility.feasible_speed_range`)."""
        lo, hi = self.config.random_setpoint.speed_range
        v_min, v_max = feasible_speed_range(self.scenario, self.config.termination.tension_floor)
        a, b = max(lo, v_min), min(hi, v_max)
        if self.config.setpoint == "random" and a > b:
            raise ConfigError(
                f"random_setpoint.speed_range: ({lo}, {hi}) m/s lies outside the feasible range "
                f"{v_min:.2f}-{v_max:.2f} m/s of scenario {self.scenario.name!r}"
            )
        return a, b

    #: what both envs expose from their model, under the same names
    SHARED = ("scenario", "physics_dt", "n_substeps", "control_dt", "episode_duration",
              "max_steps", "residual", "entries", "observation_index", "observation_scales")

    def expose(self, env: object) -> None:
        """Set the :attr:`SHARED` attributes (and ``config``, ``model``) on ``env``."""
        env.config = self.config
        env.model = self
        for name in self.SHARED:
            setattr(env, name, getattr(self, name))

    def _pack_config(self) -> np.ndarray:
        cfg = self.config
        plant = self.scenario.plant
        t = cfg.termination
        r = cfg.reward
        head = np.zeros(core.E_P0)
        head[core.E_NSUB] = self.n_substeps
        head[core.E_MODE] = {"thrust_pitch": core.MODE_THRUST_PITCH,
                             "thrust_torque": core.MODE_THRUST_TORQUE,
                             "residual": core.MODE_RESIDUAL}[cfg.action_mode]
        head[core.E_U1_LO], head[core.E_U1_HI] = cfg.thrust_range
        head[core.E_PITCH_RANGE] = cfg.pitch_range
        head[core.E_TORQUE_RANGE] = cfg.torque_range
        head[core.E_RES_THRUST] = cfg.residual_thrust_range
        head[core.E_RES_PITCH] = cfg.residual_pitch_range
        head[core.E_TAU] = self.scenario.setpoint.filter_time_constant
        head[core.E_NPREV] = len(cfg.preview_horizons)
        head[core.E_CLIP] = cfg.observation_clip
        head[core.E_OBS_CABLE] = cfg.observe_cable
        head[core.E_T_FLOOR] = t.tension_floor
        head[core.E_TERM_SLACK] = t.terminate_on_slack
        head[core.E_HANG_IMM] = t.hanging_immersion_floor
        head[core.E_TERM_HANG] = t.terminate_on_hanging
        head[core.E_IMM_FLOOR] = t.immersion_floor
        head[core.E_TERM_FLY] = t.terminate_on_fly_over
        head[core.E_CLEAR_FLOOR] = t.uav_clearance_floor
        head[core.E_TERM_UAV] = t.terminate_on_uav_water
        head[core.E_RW_V], head[core.E_RS_V] = r.velocity, r.velocity_scale
        head[core.E_RW_Z], head[core.E_RS_Z] = r.altitude, r.altitude_scale
        head[core.E_RW_E], head[core.E_RW_DA], head[core.E_RW_M] = r.effort, r.action_rate, r.margin
        head[core.E_R_TBAND], head[core.E_R_IBAND] = r.tension_band, r.immersion_band
        head[core.E_R_PENALTY] = r.termination_penalty
        head[core.E_DURATION] = self.episode_duration
        guard = cfg.tension_guard
        head[core.E_GUARD_ON] = guard.enabled
        head[core.E_GUARD_T] = guard.tension
        head[core.E_GUARD_BACK], head[core.E_GUARD_FWD] = guard.backward_pitch, guard.forward_pitch
        head[core.E_GUARD_KZ], head[core.E_GUARD_DZ] = guard.altitude_gain, guard.altitude_damping
        head[core.E_GUARD_W] = (plant.uav.mass + plant.cable.mass) * plant.water.gravity
        pitch = PitchLoopGains().pack(plant.uav.inertia, plant.options.dt)
        scales = self.observation_scales
        return np.concatenate([head, self.scenario.packed_plant(), pitch,
                               np.asarray(cfg.preview_horizons, dtype=float), scales])

    def observation_table(self) -> list[tuple[str, str, float, str]]:
        """(name, unit, scale, description) of each observation entry."""
        return [(e.name, e.unit, e.scale, e.description) for e in self.entries]

    # --- episodes ------------------------------------------------------------------------
    def draw_setpoint(self, rng: np.random.Generator) -> SpeedProfile:
        """A random piecewise-constant profile covering the episode, its speeds drawn from
        ``random_setpoint.speed_range`` within the sea state's feasible range."""
        times, speeds = self._draw_setpoint_values(rng)
        return SpeedProfile(tuple(times), tuple(speeds),
                            self.scenario.setpoint.filter_time_constant)

    def _draw_setpoint_values(self, rng: np.random.Generator) -> tuple[list[float], list[float]]:
        # draw_setpoint's switch times (s) and speeds (m/s), without the SpeedProfile
        rs = self.config.random_setpoint
        lo, hi = self.random_speed_range
        times, speeds = [0.0], []
        while True:
            speeds.append(float(rng.uniform(lo, hi)))
            nxt = times[-1] + float(rng.uniform(*rs.segment_duration_range))
            if nxt >= self.episode_duration:
                break
            times.append(nxt)
        return times, speeds

    def episode_scenario(self, rng: np.random.Generator, options: dict[str, Any]) -> Scenario:
        """The scenario of one episode: sea and setpoint drawn from ``rng``, or given.

        ``options`` may hold ``components`` (rows of amplitude m, period s, direction, phase
        rad: an exact replay of any sea), ``phases`` (rad; exact for regular seas and
        equal-energy irregular ones) and ``setpoint`` (``times``, ``speeds``).
        """
        unknown = set(options) - {"phases", "setpoint", "components"}
        if unknown:
            raise ValueError(f"reset options: unknown key {sorted(unknown)[0]!r}; allowed: "
                             "components, phases, setpoint")
        base = self.scenario
        n = base.n_components
        if "components" in options:
            sea = self._given_sea(options["components"], n)
            sea = Sea(sea.components, base.sea.current_tidal, base.sea.current_wind)
        else:
            if base.irregular:
                # a fixed realisation when phases are not drawn, so that replays are possible
                realized = base.realize(rng if self.config.random_phases and
                                        "phases" not in options else np.random.default_rng(0))
                sea = realized.sea
            else:
                sea = base.sea
            if "phases" in options:
                phases = np.asarray(options["phases"], dtype=float)
                if phases.shape != (n,) or not np.all(np.isfinite(phases)):
                    raise ValueError(f"reset options: phases must be {n} finite numbers (rad), "
                                     f"got {options['phases']!r}")
                sea = sea.with_phases(phases)
            elif self.config.random_phases and not base.irregular and n:
                sea = sea.with_phases(rng.uniform(-np.pi, np.pi, n))
        if "setpoint" in options:
            sp = options["setpoint"]
            try:
                profile = SpeedProfile(tuple(sp["times"]), tuple(sp["speeds"]),
                                       sp.get("filter_time_constant",
                                              base.setpoint.filter_time_constant))
            except (KeyError, TypeError, ValueError) as exc:
                raise ValueError(f"reset options: setpoint needs times and speeds ({exc})") \
                    from None
        elif self.config.setpoint == "random":
            profile = self.draw_setpoint(rng)
        else:
            profile = base.setpoint
        if len(profile.times) > self.n_seg:
            raise ValueError(f"reset options: setpoint has {len(profile.times)} segments, at "
                             f"most {self.n_seg} fit this env")
        if sea is base.sea and profile is base.setpoint:
            return base  # nothing drawn into the scenario itself: no copy to make
        # a shallow copy with two fields swapped: both were validated on their own, and
        # re-validating the whole scenario at every reset would cost more than the episode start
        episode = copy.copy(base)
        object.__setattr__(episode, "sea", sea)
        object.__setattr__(episode, "setpoint", profile)
        return episode

    @staticmethod
    def _given_sea(rows: Any, n: int) -> Sea:
        try:
            comps = tuple(WaveComponent(float(a), float(t), int(d), float(p))
                          for a, t, d, p in rows)
        except (TypeError, ValueError) as exc:
            raise ValueError("reset options: components must be rows of (amplitude m, period s, "
                             f"direction +-1, phase rad): {exc}") from None
        if len(comps) != n:
            raise ValueError(f"reset options: {len(comps)} components given, this env has {n}")
        return Sea(comps)

    def restart_row(self, row: np.ndarray, waves: np.ndarray, rng: np.random.Generator) -> None:
        """``write_row(row, waves, episode_scenario(rng, {}))``, the same draws and the same
        numbers, for the episodes that same-step autoreset starts without reporting them.

        Where the episodes draw only the phases of a regular sea or of an equal-energy
        irregular one, no episode ``Scenario`` is built: the packed sea is the scenario's (or
        a realisation's) with the drawn phases in their column, the start vector the
        scenario's (the realisation's), and a drawn setpoint goes to :func:`core.start_row`
        as plain numbers. In a PPO loop of 8 envs the general path took about 130 us of an ended
        step (AMD EPYC, about one step in 25 ends an episode early in training).
        """
        if self._phased_sea is None:
            self.write_row(row, waves, self.episode_scenario(rng, {}))
            return
        waves[:] = self._phased_sea
        waves[:, WAVE_PHASE] = rng.uniform(-np.pi, np.pi, self.scenario.n_components)
        if self.config.setpoint == "random":
            times, speeds = self._draw_setpoint_values(rng)
            setpoint = (np.array(times), np.array(speeds))
        else:
            setpoint = self._setpoint_arrays
        core.start_row(row, waves, self.cfg_vec, self._start, *setpoint)

    def write_row(self, row: np.ndarray, waves: np.ndarray, sc: Scenario) -> None:
        """Initial state, setpoint, current and waves of episode ``sc`` into one row."""
        # sc is this model's scenario with another sea and setpoint (episode_scenario): the
        # plant, wind, initial conditions and pitch are the model's
        waves[:] = sc.packed_sea()
        start = self._start if sc is self.scenario else self.start_vector(sc, waves)
        arrays = self._setpoint_arrays if sc.setpoint is self.scenario.setpoint \
            else self._profile_arrays(sc.setpoint)
        core.start_row(row, waves, self.cfg_vec, start, *arrays)

    def start_vector(self, sc: Scenario, waves: np.ndarray) -> np.ndarray:
        """The numbers :func:`core.start_row` needs of episode ``sc`` besides its setpoint,
        with its packed sea ``waves`` (layout ``core.ST_*``)."""
        ic = sc.initial
        theta0, thrust0 = self._pitch_thrust
        removed, added = sc.setpoint_offsets(waves)
        v = np.empty(core.N_START)
        v[core.ST_XB] = ic.x_b
        v[core.ST_HEIGHT] = ic.buoy_height_above_surface
        v[core.ST_AL] = ic.alpha
        v[core.ST_ALD] = ic.alpha_dot
        v[core.ST_TH] = theta0
        v[core.ST_OM] = ic.omega_u
        v[core.ST_Y1] = initial_lag_output(sc.plant, thrust0)
        v[core.ST_CUR] = sc.sea.current
        v[core.ST_REMOVED] = removed
        v[core.ST_ADDED] = added
        v[core.ST_FROM_BUOY] = sc.plant.options.setpoint_starts_at_buoy_velocity
        v[core.ST_ZREF] = np.nan if sc.altitude_reference is None else sc.altitude_reference
        return v

    @staticmethod
    def _profile_arrays(profile: SpeedProfile) -> tuple[np.ndarray, np.ndarray]:
        return np.array(profile.times, dtype=float), np.array(profile.speeds, dtype=float)

    @staticmethod
    def episode_info(sc: Scenario) -> dict[str, Any]:
        """What an episode drew, for replay through ``reset(options=...)``."""
        return {
            "sea_phases": [c.phase for c in sc.sea.components],
            "sea_components": [[c.amplitude, c.period, c.direction, c.phase]
                               for c in sc.sea.components],
            "setpoint_times": list(sc.setpoint.times),
            "setpoint_speeds": list(sc.setpoint.speeds),
        }
