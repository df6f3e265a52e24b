"""Physical parameters (Table I of Kourani & Daher, ICRA 2021) and model switches.

Every field carries its SI unit. The dataclasses are frozen pydantic dataclasses, so a YAML
mapping of the same shape is validated through them: unknown keys, wrong types and impossible
values fail with the dotted key in the message.

Two named *profiles* bundle parameters and switches (:func:`profile`):

* ``icra2021`` -- the authors' Simulink model as ``shared/spec/icra2021-reference-model.md``
  describes it, quirks included (forward Euler at 2 ms, lumped-cable inertia from their
  parameter file, heave friction copied from surge, their rotation convention, ...).
* ``default`` -- the physically consistent model: cable inertia from the paper's definitions,
  heave friction from heave velocity, a consistent rotation, RK4 at 2 ms.

The differences are switches in :class:`ModelOptions`; the equations exist once.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Annotated, Literal

from pydantic import ConfigDict, Field, model_validator
from pydantic.dataclasses import dataclass

__all__ = [
    "PROFILES",
    "ActuatorParams",
    "BuoyParams",
    "CableParams",
    "ModelOptions",
    "PlantParams",
    "UAVParams",
    "WaterParams",
    "profile",
]

#: pydantic config shared by every parameter dataclass: typos in a YAML file are errors.
STRICT = ConfigDict(extra="forbid")

Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegative = Annotated[float, Field(ge=0, allow_inf_nan=False)]
Finite = Annotated[float, Field(allow_inf_nan=False)]


@dataclass(frozen=True, config=STRICT)
class WaterParams:
    """Sea water and gravity."""

    density: Positive = 1000.0  # rho_w, water density (kg/m^3)
    kinematic_viscosity: Positive = 1.787e-6  # nu_w, kinematic viscosity (m^2/s)
    gravity: Positive = 9.81  # g, gravitational acceleration (m/s^2)
    mean_level: Finite = 10.0  # H, height of the mean water level in the earth frame (m)


@dataclass(frozen=True, config=STRICT)
class BuoyParams:
    """Cuboid buoy, ``length`` x ``height`` x ``height`` (spec section 2.4)."""

    length: Positive = 0.8  # l_b, length along the tow direction (m)
    height: Positive = 0.25  # h_b, height; the width equals the height (m)
    mass: Positive = 12.5  # m_b, mass (kg); rho_w V_b / 4 puts the design immersion at 1/4
    added_mass_surge: NonNegative = 0.625  # a_11, surge added mass (kg)
    added_mass_heave: NonNegative = 12.5  # a_33, heave added mass (kg)
    radiation_damping_surge: NonNegative = 0.0  # b_11, surge potential damping (N s/m)
    # b_33 = 2 m_b omega_h with omega_h = 2 pi / 5.7 s, the authors' value, kept in every case
    radiation_damping_heave: NonNegative = 2.0 * 12.5 * 2.0 * math.pi / 5.7  # b_33 (N s/m)
    skin_friction_coefficients: tuple[NonNegative, NonNegative] = (5e-3, 9e-3)  # C_S (-), paper
    reynolds_floor: Positive = 5e4  # lower clamp of the ITTC-57 Reynolds number (-)

    @property
    def volume(self) -> float:
        """Buoy volume V_b (m^3)."""
        return self.length * self.height * self.height

    @property
    def waterplane_area(self) -> float:
        """Horizontal cross-section l_b h_b (m^2)."""
        return self.length * self.height


@dataclass(frozen=True, config=STRICT)
class UAVParams:
    """Planar quadrotor."""

    mass: Positive = 1.8  # m_u, mass (kg)
    inertia: Positive = 0.03  # J_u, pitch moment of inertia (kg m^2)


#: Effective Young's modulus of a stranded steel wire rope on its metallic area (Pa), and the
#: density of steel (kg/m^3): a rope of the stated 0.5 kg over 7 m has 9.1 mm^2 of steel
#: (a 4 mm 7x7 wire rope), hence EA = 9.1e5 N.
STEEL_ROPE_MODULUS = 100e9
STEEL_DENSITY = 7850.0


@dataclass(frozen=True, config=STRICT)
class CableParams:
    """Tether between the buoy's and the UAV's centres of mass.

    ``axial_rigidity`` and ``damping_ratio`` act only under ``ModelOptions.cable = "elastic"``:
    the tension is then T = max(0, k (r - l) + c r') while r > l and 0 otherwise, with
    k = EA / l and c = 2 zeta sqrt(k mu) for the reduced mass mu of the axial mode
    (:attr:`PlantParams.cable_stiffness`, :attr:`PlantParams.cable_damping`).
    """

    length: Positive = 7.0  # l, cable length (m)
    mass: NonNegative = 0.5  # m_c, cable mass (kg)
    # EA of a steel wire rope of this mass and length (STEEL_ROPE_MODULUS, STEEL_DENSITY) (N)
    axial_rigidity: Positive = STEEL_ROPE_MODULUS * 0.5 / (STEEL_DENSITY * 7.0)
    # zeta, damping ratio of the axial (UAV against buoy) mode of the taut cable (-): internal
    # friction of a stranded rope, of the order of 0.05-0.2
    damping_ratio: NonNegative = 0.1


@dataclass(frozen=True, config=STRICT)
class ActuatorParams:
    """First-order rotor lag and the saturations after it (spec section 2.10)."""

    motor_time_constant: Positive = 1.0 / 15.0  # T_m, thrust and torque lag (s)
    thrust_min: NonNegative = 0.0  # lower limit of the applied thrust u_1 (N)
    thrust_max: Positive = 80.0  # upper limit of u_1, 4 K with K = 20 N per rotor (N)
    torque_max: Positive = 5.64  # |u_2| limit, K L 1.41 with arm L = 0.2 m (N m)

    @model_validator(mode="after")
    def _ordered(self) -> ActuatorParams:
        if self.thrust_min >= self.thrust_max:
            raise ValueError(
                f"thrust_min ({self.thrust_min}) must be below thrust_max ({self.thrust_max})"
            )
        return self


@dataclass(frozen=True, config=STRICT)
class AeroParams:
    """UAV aerodynamics, from the authors' parameter file (used only when a scenario has wind)."""

    air_density: Positive = 1.225  # rho_a (kg/m^3)
    drag_coefficient: NonNegative = 0.2  # C_d of the UAV (-)
    area_x: NonNegative = 0.0331  # cross-section facing x (m^2)
    area_z: NonNegative = 0.05  # cross-section facing z (m^2)


@dataclass(frozen=True, config=STRICT)
class ModelOptions:
    """Switches that tell the two profiles apart. Each names the paper/spec item it settles."""

    integrator: Literal["euler", "rk4"] = "rk4"  # time stepping of the plant
    dt: Positive = 0.002  # physics step T (s)
    # M_a, J_a and the alpha-row gravity torque (spec 11.8): "authors" = (m_u+m_c) l,
    # m_u l^2 + m_u (l/2)^2 + m_u l/12 and m_u g l cos(alpha); "rod" = the paper's m_u l + m_c l/2,
    # m_u l^2 + m_c l^2/3 and M_a g cos(alpha) (a uniform cable, consistent with the Lagrangian)
    cable_inertia: Literal["authors", "rod"] = "rod"
    # heave skin friction (spec 2.6 selector bug): "surge_copy" = D_S[1] used for heave too
    heave_friction: Literal["surge_copy", "heave"] = "heave"
    # body-frame velocity for friction (spec 11.11): "authors" = R eta, "consistent" = R^T eta
    friction_frame: Literal["authors", "consistent"] = "consistent"
    # skin-friction coefficient: "ittc" = 0.075/(log10 Re - 2)^2 (the model), "constant" = C_S
    friction_law: Literal["ittc", "constant"] = "ittc"
    # |theta_b| clip (rad); None leaves atan(slope) unclipped (spec 2.3)
    buoy_pitch_limit: Annotated[float, Field(gt=0, lt=math.pi / 2)] | None = None
    buoy_pitch_zero_at_start: bool = False  # the model's IC block forces theta_b(0) = 0
    # tension output (spec 2.9): doubly finite-differenced UAV position, or the analytic
    # UAV radial balance with l alpha_dot^2
    tension: Literal["finite_difference", "analytic"] = "analytic"
    # cable model: "rigid" = r = l always (the paper, eq_dynamic_model_expended; tension may go
    # negative); "elastic" = a tension-only spring-damper, the UAV a free body while slack
    # (uavbuoy_gym.cable). "elastic" needs the RK4 integrator
    cable: Literal["rigid", "elastic"] = "elastic"
    # the elastic cable's axial mode sets the step: the plant step is split into substeps of
    # at most this value of omega_axial * h (-); RK4 is stable below 2.83 on the imaginary axis
    cable_max_omega_h: Annotated[float, Field(gt=0, le=2.5)] = 1.0
    # thrust motor initial output: "authors" = a W_0 (spec 2.10), "steady" = W_0
    motor_init: Literal["authors", "steady"] = "steady"
    # height above mean level where Stokes drift is evaluated, U_s = A^2 omega k e^{2 k z} (m);
    # the authors use z = -Delta_h/2 = 0.03125 m
    stokes_drift_height: Finite = 0.0
    # the authors' velocity-reference filter subtracts all Stokes drift but adds back only the
    # first component's, so V-bar settles at V0 - u_s2 (spec 3.1)
    setpoint_drops_second_stokes: bool = False
    # where the velocity reference starts: the authors' filter starts at zero state, i.e. at
    # V-bar(0) = current + first Stokes drift, however the buoy moves with the waves at t = 0;
    # True starts it at the buoy's initial surge velocity, so that e_V(0) = 0 in any wave phase
    setpoint_starts_at_buoy_velocity: bool = True
    # the env's control steps evaluate a sea of at least 8 components at the elastic cable's
    # RK4 stages from moments taken once per control step (uavbuoy_gym.sea_expansion: within
    # 1.3e-12 of the exact sums, 1e-13 in the residual agent's training); False sums every
    # component at every stage. The closed-loop runner always sums them
    sea_expansion: bool = True


@dataclass(frozen=True, config=STRICT)
class PlantParams:
    """Everything the plant needs: Table I plus the model switches."""

    water: WaterParams = WaterParams()
    buoy: BuoyParams = BuoyParams()
    uav: UAVParams = UAVParams()
    cable: CableParams = CableParams()
    actuators: ActuatorParams = ActuatorParams()
    aero: AeroParams = AeroParams()
    options: ModelOptions = ModelOptions()

    @model_validator(mode="after")
    def _floats(self) -> PlantParams:
        if self.options.cable == "elastic" and self.options.integrator != "rk4":
            raise ValueError(
                "options.cable: 'elastic' needs options.integrator 'rk4' (forward Euler "
                "amplifies the cable's axial oscillation at any step)"
            )
        if self.options.cable == "elastic" and self.options.cable_inertia != "rod":
            raise ValueError(
                "options.cable: 'elastic' carries the cable's mass as a uniform line, whose "
                "rigid limit is the 'rod' inertia; options.cable_inertia must be 'rod'"
            )
        displaced = self.water.density * self.buoy.volume
        if self.buoy.mass >= displaced:
            raise ValueError(
                f"buoy.mass: {self.buoy.mass} kg must be below the displaced water mass "
                f"rho_w V_b = {displaced:g} kg, or the buoy sinks"
            )
        return self

    @property
    def lumped_cable_mass_moment(self) -> float:
        """M_a, first moment of the UAV + cable about the buoy (kg m), eq_dynamic_model_expended."""
        m_u, m_c, l = self.uav.mass, self.cable.mass, self.cable.length
        if self.options.cable_inertia == "authors":
            return (m_u + m_c) * l
        return m_u * l + m_c * l / 2.0

    @property
    def lumped_cable_inertia(self) -> float:
        """J_a, moment of inertia of the UAV + cable about the buoy (kg m^2)."""
        m_u, m_c, l = self.uav.mass, self.cable.mass, self.cable.length
        if self.options.cable_inertia == "authors":
            # the authors' parameter file: m_u where m_c is meant and l/12 where l^2/12 is meant
            return m_u * l**2 + (m_u * (l / 2.0) ** 2 + m_u * l / 12.0)
        return m_u * l**2 + m_c * l**2 / 3.0

    @property
    def alpha_gravity_moment(self) -> float:
        """Coefficient of g cos(alpha) in the alpha equation (kg m)."""
        if self.options.cable_inertia == "authors":
            return self.uav.mass * self.cable.length
        return self.lumped_cable_mass_moment

    @property
    def cable_stiffness(self) -> float:
        """k = EA / l, the axial stiffness of the elastic cable (N/m)."""
        return self.cable.axial_rigidity / self.cable.length

    @property
    def cable_node_masses(self) -> tuple[float, float, float]:
        """Masses of the elastic cable's two-node model (kg): the buoy node
        ``m_b + m_c / 3``, the UAV node ``m_u + m_c / 3`` and their coupling ``m_c / 6``.

        The cable is a straight uniform line between the attachment points with the consistent
        mass matrix m_c / 6 [[2, 1], [1, 2]]: at r = l its kinetic energy is exactly the rigid
        rod's, so the rigid limit is the ``rod`` cable inertia (M_a = m_u l + m_c l / 2,
        J_a = m_u l^2 + m_c l^2 / 3) and its weight is half on each end.
        """
        m_c = self.cable.mass
        return self.buoy.mass + m_c / 3.0, self.uav.mass + m_c / 3.0, m_c / 6.0

    def _axial_omega(self, buoy_node: float) -> float:
        # modes of M = [[B, c], [c, U]] against K = k [[1, -1], [-1, 1]]:
        # omega^2 = k (B + U + 2 c) / (B U - c^2)
        _, uav, c = self.cable_node_masses
        return math.sqrt(
            self.cable_stiffness * (buoy_node + uav + 2.0 * c) / (buoy_node * uav - c * c)
        )

    @property
    def cable_axial_omega(self) -> float:
        """Natural frequency of the taut cable's axial mode along x (rad/s), the buoy's surge
        added mass included."""
        return self._axial_omega(self.cable_node_masses[0] + self.buoy.added_mass_surge)

    @property
    def cable_damping(self) -> float:
        """c = 2 zeta sqrt(k mu) = 2 zeta k / omega_axial, the elastic cable's damping (N s/m)."""
        return 2.0 * self.cable.damping_ratio * self.cable_stiffness / self.cable_axial_omega

    @property
    def cable_substeps(self) -> int:
        """RK4 substeps per physics step: 1 for the rigid cable; for the elastic one the fewest
        that keep omega_max h <= ``options.cable_max_omega_h``, with omega_max the axial
        frequency against the buoy node without added mass (an upper bound over directions)."""
        if self.options.cable == "rigid":
            return 1
        omega_max = self._axial_omega(self.cable_node_masses[0])
        return max(1, math.ceil(omega_max * self.options.dt / self.options.cable_max_omega_h))

    @property
    def motor_decay(self) -> float:
        """a = exp(-T / T_m): the exact (ZOH) one-step decay of the rotor lag (-)."""
        return math.exp(-self.options.dt / self.actuators.motor_time_constant)

    def with_options(self, **changes: object) -> PlantParams:
        """A copy with some :class:`ModelOptions` fields replaced."""
        return replace(self, options=replace(self.options, **changes))


_ICRA2021_OPTIONS = ModelOptions(
    integrator="euler",
    cable="rigid",
    dt=0.002,
    cable_inertia="authors",
    heave_friction="surge_copy",
    friction_frame="authors",
    friction_law="ittc",
    buoy_pitch_limit=0.15,
    buoy_pitch_zero_at_start=True,
    tension="finite_difference",
    motor_init="authors",
    stokes_drift_height=0.03125,
    setpoint_drops_second_stokes=True,
    setpoint_starts_at_buoy_velocity=False,
)

#: The named physics profiles.
PROFILES: dict[str, PlantParams] = {
    "icra2021": PlantParams(options=_ICRA2021_OPTIONS),
    "default": PlantParams(),
}


def profile(name: str) -> PlantParams:
    """The named physics profile (``"icra2021"`` or ``"default"``)."""
    try:
        return PROFILES[name]
    except KeyError:
        raise ValueError(
            f"unknown physics profile {name!r}; allowed: {', '.join(sorted(PROFILES))}"
        ) from None
