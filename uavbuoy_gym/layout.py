"""Array layouts shared by the compiled kernels.

The kernels read parameters, state and outputs from flat float64 arrays, because numba passes
an array for a fraction of the cost of a tuple of fifty floats. The indices below are
module-level ints, so numba folds them as constants. :func:`pack_plant` is the only place that
fills a parameter array.
"""

from __future__ import annotations

import numpy as np

from uavbuoy_gym.params import PlantParams

# --- plant parameter vector ------------------------------------------------------------
(
    P_G,  # gravity (m/s^2)
    P_RHO,  # water density (kg/m^3)
    P_NU,  # kinematic viscosity (m^2/s)
    P_H,  # mean water level, absolute (m)
    P_LB,  # buoy length (m)
    P_HB,  # buoy height = width (m)
    P_MB,  # buoy mass (kg)
    P_A11,  # surge added mass (kg)
    P_A33,  # heave added mass (kg)
    P_B11,  # surge radiation damping (N s/m)
    P_B33,  # heave radiation damping (N s/m)
    P_CS1,  # constant skin friction coefficient, surge (-)
    P_CS2,  # constant skin friction coefficient, heave (-)
    P_RE_MIN,  # Reynolds floor (-)
    P_MU,  # UAV mass (kg)
    P_JU,  # UAV pitch inertia (kg m^2)
    P_L,  # cable length (m)
    P_MC,  # cable mass (kg)
    P_MA,  # M_a (kg m)
    P_JA,  # J_a (kg m^2)
    P_GA,  # coefficient of g cos(alpha) in the alpha row (kg m)
    P_TM,  # motor time constant (s)
    P_MOTOR_A,  # exp(-dt / T_m) (-)
    P_U1_MIN,  # thrust limits (N)
    P_U1_MAX,
    P_U2_MAX,  # torque limit (N m)
    P_DT,  # physics step (s)
    P_RK4,  # 1: RK4, 0: forward Euler
    P_HEAVE_COPY,  # 1: heave skin friction = surge skin friction (authors)
    P_FRAME_AUTHORS,  # 1: authors' body-frame rotation for friction
    P_ITTC,  # 1: ITTC-57 friction line, 0: constant C_S
    P_PITCH_LIMIT,  # |theta_b| clip (rad), inf for none
    P_PITCH_ZERO0,  # 1: theta_b = 0 at k = 0
    P_TENSION_FD,  # 1: tension from the doubly differenced UAV position
    P_VOL,  # buoy volume (m^3)
    P_PITCH_TAN,  # tan, sin and cos of the pitch clip (-)
    P_PITCH_SIN,
    P_PITCH_COS,
    P_AERO_KX,  # 0.5 rho_a C_d A_x of the UAV (kg/m)
    P_AERO_KZ,  # 0.5 rho_a C_d A_z (kg/m)
    P_WIND_ON,  # 1: wind and UAV drag act
    P_WIND_MEAN,  # mean wind along x (m/s)
    P_GUST0,  # (amplitude, omega, phase) of each gust follow
) = range(43)
_N_GUST_SLOTS = 3 * 4  # four gust slots (uavbuoy_gym.wind.MAX_GUSTS)
(
    P_CABLE_ELASTIC,  # 1: slack-capable elastic cable (uavbuoy_gym.cable), 0: rigid
    P_CABLE_K,  # axial stiffness k = EA / l (N/m)
    P_CABLE_C,  # axial damping c (N s/m)
    P_CABLE_NSUB,  # RK4 substeps per physics step (-)
    P_NODE_B,  # elastic cable's node masses: buoy m_b + m_c/3, UAV m_u + m_c/3, coupling m_c/6
    P_NODE_U,
    P_NODE_C,
    P_SEA_EXPANSION,  # 1: the env's control steps take the sea from its expansion
) = range(P_GUST0 + _N_GUST_SLOTS, P_GUST0 + _N_GUST_SLOTS + 8)
N_PLANT_PARAMS = P_SEA_EXPANSION + 1

# --- plant state vector ----------------------------------------------------------------
(
    S_XB,  # buoy x (m)
    S_ZB,  # buoy z, absolute (m)
    S_AL,  # cable elevation alpha (rad)
    S_XBD,  # buoy x velocity (m/s)
    S_ZBD,  # buoy z velocity (m/s)
    S_ALD,  # alpha rate (rad/s)
    S_TH,  # UAV pitch theta_u, clockwise (rad)
    S_OM,  # UAV pitch rate (rad/s)
    S_Y1,  # thrust motor output before saturation (N)
    S_Y2,  # torque motor output before saturation (N m)
    S_K,  # physics step counter (-); t = k dt
    S_M1X,  # backward-difference memories x_u/T, z_u/T (m/s)
    S_M1Z,
    S_M2X,  # backward-difference memories x_u'/T, z_u'/T (m/s^2)
    S_M2Z,
    S_XU,  # UAV position, absolute (m): integrated under the elastic cable, unused if rigid
    S_ZU,
    S_XUD,  # UAV velocity (m/s): integrated under the elastic cable, unused if rigid
    S_ZUD,
) = range(19)
N_STATE = 19
N_MECH = 8  # the integrated mechanical states S_XB..S_OM of the rigid cable

# --- plant outputs at one step (algebraic functions of the state) -----------------------
(
    Y_XBDD,  # buoy accelerations and alpha_ddot (m/s^2, rad/s^2)
    Y_ZBDD,
    Y_ALDD,
    Y_THDD,  # UAV pitch acceleration (rad/s^2)
    Y_U1,  # applied thrust after lag and saturation (N)
    Y_U2,  # applied torque (N m)
    Y_VIM,  # immersed volume (m^3)
    Y_AWT,  # wetted area (m^2)
    Y_ZETA,  # absolute surface elevation at the buoy (m)
    Y_VWX,  # water velocity at the buoy (m/s)
    Y_VWZ,
    Y_THW,  # unsaturated wave slope angle (rad)
    Y_THB,  # buoy pitch (rad)
    Y_TENSION,  # cable tension at the UAV, from its radial balance (N)
    Y_XUD,  # UAV velocity by backward difference over the last physics step (m/s)
    Y_ZUD,
    Y_XU,  # UAV position, absolute (m)
    Y_ZU,
    Y_ZETA_U,  # absolute surface elevation under the UAV (m)
    Y_TIME,  # t = k dt (s)
    Y_XUDD,  # UAV acceleration (m/s^2): elastic cable only, zero if rigid
    Y_ZUDD,
    Y_DIST,  # distance r between the attachment points (m): l if rigid
    Y_DISTD,  # its rate r' (m/s): 0 if rigid
    Y_AXIAL,  # elastic cable's spring-damper force, zero while slack (N); = Y_TENSION if rigid
) = range(25)
N_OUTPUTS = 25


def pack_plant(p: PlantParams) -> np.ndarray:
    """The parameter vector of a :class:`PlantParams` for the kernels."""
    o = p.options
    v = np.zeros(N_PLANT_PARAMS)
    v[P_G] = p.water.gravity
    v[P_RHO] = p.water.density
    v[P_NU] = p.water.kinematic_viscosity
    v[P_H] = p.water.mean_level
    v[P_LB] = p.buoy.length
    v[P_HB] = p.buoy.height
    v[P_MB] = p.buoy.mass
    v[P_A11] = p.buoy.added_mass_surge
    v[P_A33] = p.buoy.added_mass_heave
    v[P_B11] = p.buoy.radiation_damping_surge
    v[P_B33] = p.buoy.radiation_damping_heave
    v[P_CS1], v[P_CS2] = p.buoy.skin_friction_coefficients
    v[P_RE_MIN] = p.buoy.reynolds_floor
    v[P_MU] = p.uav.mass
    v[P_JU] = p.uav.inertia
    v[P_L] = p.cable.length
    v[P_MC] = p.cable.mass
    v[P_MA] = p.lumped_cable_mass_moment
    v[P_JA] = p.lumped_cable_inertia
    v[P_GA] = p.alpha_gravity_moment
    v[P_TM] = p.actuators.motor_time_constant
    v[P_MOTOR_A] = p.motor_decay
    v[P_U1_MIN] = p.actuators.thrust_min
    v[P_U1_MAX] = p.actuators.thrust_max
    v[P_U2_MAX] = p.actuators.torque_max
    v[P_DT] = o.dt
    v[P_RK4] = o.integrator == "rk4"
    v[P_HEAVE_COPY] = o.heave_friction == "surge_copy"
    v[P_FRAME_AUTHORS] = o.friction_frame == "authors"
    v[P_ITTC] = o.friction_law == "ittc"
    v[P_PITCH_LIMIT] = np.inf if o.buoy_pitch_limit is None else o.buoy_pitch_limit
    v[P_PITCH_ZERO0] = o.buoy_pitch_zero_at_start
    v[P_TENSION_FD] = o.tension == "finite_difference"
    v[P_VOL] = p.buoy.volume
    lim = v[P_PITCH_LIMIT]
    v[P_PITCH_TAN] = np.inf if np.isinf(lim) else np.tan(lim)
    v[P_PITCH_SIN] = 1.0 if np.isinf(lim) else np.sin(lim)
    v[P_PITCH_COS] = 0.0 if np.isinf(lim) else np.cos(lim)
    a = p.aero
    v[P_AERO_KX] = 0.5 * a.air_density * a.drag_coefficient * a.area_x
    v[P_AERO_KZ] = 0.5 * a.air_density * a.drag_coefficient * a.area_z
    v[P_CABLE_ELASTIC] = o.cable == "elastic"
    v[P_CABLE_K] = p.cable_stiffness
    v[P_CABLE_C] = p.cable_damping
    v[P_CABLE_NSUB] = p.cable_substeps
    v[P_NODE_B], v[P_NODE_U], v[P_NODE_C] = p.cable_node_masses
    v[P_SEA_EXPANSION] = o.sea_expansion
    return v
