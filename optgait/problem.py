"""Gait problems: typed, frozen configuration loaded from TOML files.

A problem file has one table per section below. Every physical quantity is in SI units
(metres, seconds, kilograms, newtons) except joint ranges of motion, which are in degrees
because that is how they are measured and published. Field docstrings say what each value
does to the solution.

Loading is strict: unknown keys (with the closest valid key suggested), wrong types,
non-finite or out-of-range values and inconsistent combinations raise
:class:`optgait.errors.ProblemError`, which names the file and the dotted field path.
"""

from __future__ import annotations

import dataclasses
import difflib
import enum
import math
import sys
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from optgait.errors import ProblemError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib


def _num(default: float, unit: str, **bounds: float) -> Any:
    """Declare a numeric field with its unit and allowed range (``gt``, ``ge``, ``lt``, ``le``)."""
    return field(default=default, metadata={"unit": unit, **bounds})


class Side(str, enum.Enum):
    """A side of the body."""

    LEFT = "left"
    RIGHT = "right"

    def other(self) -> Side:
        """The opposite side."""
        return Side.RIGHT if self is Side.LEFT else Side.LEFT


class InitialStance(str, enum.Enum):
    """How the feet stand before the first step."""

    STAGGERED = "staggered"
    """The first swing foot stands one step length behind the stance foot (seeds 001, 002)."""
    PARALLEL = "parallel"
    """Both feet side by side; the first step is a full step length from the stance foot."""


class BoundaryKind(str, enum.Enum):
    """Boundary conditions of the trajectory."""

    REST_TO_REST = "rest_to_rest"
    """CoM at rest (zero velocity and acceleration) at both ends, as in seed 002."""
    PERIODIC = "periodic"
    """Final CoM state equals the initial one shifted by the walk (mirrored for odd steps)."""


class ZmpReference(str, enum.Enum):
    """Which ZMP path the tracking term of the objective follows."""

    SUPPORT_CENTRE = "support_centre"
    """Centre of the stance sole in single support, moving linearly across double support."""
    HUMAN_LIKE = "human_like"
    """Seed 001 eqs. 1-2: heel to toe in single support (see ``optgait.patterns.human_like``)."""


class SolverName(str, enum.Enum):
    """NLP solver backends."""

    AUTO = "auto"
    """The default: the banded backend where it applies, Ipopt where it does not and wherever
    the banded result is in doubt (failed, raised, infeasible to confirm; see
    ``optgait.nlp.solve``)."""
    IPOPT = "ipopt"
    """Ipopt with MUMPS: every problem."""
    FATROP = "fatrop"
    """fatrop's Riccati interior point (``optgait.nlp.fatrop``): no ``constraints.com_height``
    and no periodic boundary (see :func:`fatrop_unsupported`)."""
    BANDED = "banded"
    """optgait's interior point on the B-spline form (``optgait.nlp.banded``): one banded
    Cholesky per iteration; needs a prescribed CoM height (see :func:`banded_unsupported`)."""


class LinearSolver(str, enum.Enum):
    """Ipopt linear solvers available without a licence."""

    MUMPS = "mumps"


class WarmStart(str, enum.Enum):
    """Initial guess of the NLP."""

    LIP = "lip"
    """Closed-form pattern: CoM on the ZMP reference smoothed by the pendulum time constant."""
    NONE = "none"
    """CoM resting over the ZMP reference at the nominal height; no smoothing."""


class RobotModel(str, enum.Enum):
    """Which whole-body model verifies the gait (``optgait.wholebody.models.model_for``)."""

    NONE = "none"
    """No whole-body model: the gait is not verified beyond the point-mass check."""
    SEED000_WAP2 = "seed000_wap2"
    """Seed 000: WAP-2 exoskeleton plus wearer (l1 = 0.38 m, l2 = 0.465 m)."""
    SEED001_BIPED12 = "seed001_biped12"
    """Seed 001 Table 1: 12-DOF biped (hip 3, knee 1, ankle 2 per leg)."""
    SEED002_BIPED14 = "seed002_biped14"
    """Seed 002 Table 3: 14-DOF biped with a 2-DOF balance weight."""
    URDF = "urdf"
    """Any biped read from ``robot.urdf``, with the frames named in ``[robot.frames]``."""


class SolePoints(str, enum.Enum):
    """Where the contact forces of a sole are computed."""

    MODEL = "model"
    """The model's own: A, B, C for seed 002 (its Fig. 5), the four corners otherwise."""
    CORNERS = "corners"
    """The four corners of the ``[foot]`` rectangle."""
    ABC = "abc"
    """Seed 002 Fig. 5 from ``[foot]``: A at the heel edge (laterally centred), B and C at
    the inner and outer toe corners."""


@dataclass(frozen=True)
class RobotFrames:
    """Frames of a URDF biped, and the sole points of any model.

    The frame names are read only with ``robot.model = "urdf"``; each is a Pinocchio frame
    of the loaded model (a link, or a joint of the URDF). The seed models and the URDFs
    optgait exports use these default names. ``sole_points`` applies to every model.
    """

    left_ankle: str = "left_ankle"
    """Frame at the left ankle joint centre; the sole plane is ``foot.ankle_height`` below."""
    right_ankle: str = "right_ankle"
    """Frame at the right ankle joint centre."""
    left_hip: str = "left_hip"
    """Frame at the left hip joint centre."""
    right_hip: str = "right_hip"
    """Frame at the right hip joint centre."""
    trunk: str = "trunk"
    """Frame whose orientation the whole-body IK holds (pelvis or trunk)."""
    sole_points: SolePoints = SolePoints.MODEL
    """Contact points of each sole (a URDF biped's ``model`` points are the corners)."""


@dataclass(frozen=True)
class Robot:
    """Point-mass robot with two two-link legs (seed 000 Fig. 3)."""

    mass: float = _num(48.0, "kg", gt=0.0)
    """Total mass [kg]. Scales the ground force of the friction cone and the ankle-torque proxy."""
    com_height: float = _num(0.8, "m", gt=0.0)
    """c_z(0): CoM height above the ground while standing [m] (seed 001 eq. 14)."""
    hip_offset: float = _num(0.0, "m")
    """l_h: vertical distance from the CoM down to the hip joints [m] (seed 000 eq. 8).
    Positive when the hips are below the CoM. Raises or lowers the hips inside the stability
    circle."""
    hip_width: float = _num(0.2, "m", ge=0.0)
    """Lateral distance between the two hip joints [m]."""
    thigh_length: float = _num(0.4, "m", gt=0.0)
    """l1: hip-to-knee link length [m]."""
    shank_length: float = _num(0.4, "m", gt=0.0)
    """l2: knee-to-ankle link length [m]."""
    knee_flexion_min: float = _num(5.0, "deg", ge=0.0, lt=180.0)
    """Most extended knee angle [deg], 0 = straight. Sets the outer radius r_max of the
    stability circle. At least 1 deg when the hip angle is constrained: at a straight knee
    the thigh angle is not differentiable in the leg length."""
    knee_flexion_max: float = _num(140.0, "deg", gt=0.0, le=180.0)
    """Most flexed knee angle [deg]. Sets the inner radius r_min (180 gives |l1 - l2|)."""
    hip_flexion_min: float = _num(-20.0, "deg", ge=-90.0, le=90.0)
    """Largest hip extension as a negative flexion angle [deg] (thigh behind the vertical)."""
    hip_flexion_max: float = _num(100.0, "deg", ge=-90.0, le=150.0)
    """Largest hip flexion [deg] (thigh ahead of the vertical)."""
    model: RobotModel = RobotModel.NONE
    """Whole-body model used for verification (not read by the NLP). A seed model's mass,
    standing CoM height, hip width and leg lengths agree with its bundled problem file."""
    urdf: str | None = None
    """URDF file of the whole-body model, relative to the problem file; required with
    ``model = "urdf"`` and refused with any other model."""
    frames: RobotFrames = field(default_factory=RobotFrames)
    """Frames of a URDF biped."""


@dataclass(frozen=True)
class Foot:
    """Sole around the ankle: a rectangle (seed 001 Fig. 3: l_f, l_b), or a polygon.

    The support polygon of the NLP, the check and the figures is the rectangle of ``heel``,
    ``toe``, ``inner`` and ``outer`` unless ``vertices`` gives the sole explicitly (e.g. the
    A, B, C triangle of seed 002 Fig. 5, where the foot touches the ground).
    """

    heel: float = _num(0.06, "m", ge=0.0)
    """l_b: distance from the ankle back to the heel edge [m]."""
    toe: float = _num(0.12, "m", ge=0.0)
    """l_f: distance from the ankle forward to the toe edge [m]."""
    inner: float = _num(0.04, "m", ge=0.0)
    """Distance from the ankle to the inner (medial) sole edge [m]."""
    outer: float = _num(0.06, "m", ge=0.0)
    """Distance from the ankle to the outer (lateral) sole edge [m]."""
    ankle_height: float = _num(0.08, "m", ge=0.0)
    """l_n: ankle joint height above the sole [m]; the leg ends at the ankle."""
    vertices: tuple[tuple[float, float], ...] | None = field(
        default=None, metadata={"unit": "m"})
    """Explicit sole polygon of the left foot, ``[[x, y], ...]`` relative to its ankle [m]
    (x forward, y to the left, i.e. outward): 3 or 4 vertices of a convex polygon in
    counter-clockwise order with an area > 0. The right sole is its mirror image (y -> -y).
    Default (none): the ``heel``/``toe``/``inner``/``outer`` rectangle."""


@dataclass(frozen=True)
class Footsteps:
    """Footholds as decision variables (``optgait.footholds``, ``[gait.footsteps]``).

    With ``optimise``, the planar position of every foothold after the first stance of each
    foot is chosen by the NLP (the nominal footholds of ``[gait]`` are its initial guess),
    each step bounded relative to the foothold of the other foot it is taken from. A
    periodic walk keeps its last foothold of each foot nominal (they repeat the first ones
    shifted by the walk).
    """

    optimise: bool = False
    """Make the footholds decision variables (Ipopt only: ``auto`` routes the problem to
    it). Off: the footholds of ``[gait]``, and exactly the fixed-foothold NLP."""
    step_length_min: float = _num(0.0, "m")
    """Smallest step length: new foothold minus the other foot's foothold, along x [m]."""
    step_length_max: float = _num(0.5, "m")
    """Largest step length [m]."""
    step_width_min: float | None = field(default=None, metadata={"unit": "m", "ge": 0.0})
    """Smallest lateral distance between the new foothold and the other foot's (the left
    foot to the left) [m]; at least 2 x ``foot.inner``, so the soles never overlap.
    Default (none): 2 x ``foot.inner``, the soles' inner edges touching."""
    step_width_max: float = _num(0.5, "m", ge=0.0)
    """Largest lateral distance between the new foothold and the other foot's [m]."""
    nominal_box: float | None = field(default=None, metadata={"unit": "m", "ge": 0.0})
    """Half-size of a square box around each nominal foothold that the chosen one stays in,
    along x and y [m]; default (none): no box, the step bounds alone."""


@dataclass(frozen=True)
class Timing:
    """Phase durations as decision variables (``optgait.timing``, ``[gait.timing]``).

    With ``optimise``, each step's three phases (takeoff double support, single support,
    landing double support) have free durations; the step period is their sum. The node
    count of every phase stays that of the nominal timing of ``[gait]`` on the grid
    ``discretisation.dt``, so each phase's time step is its duration over its node count.
    The standing phases at the start and end keep their durations.
    """

    optimise: bool = False
    """Make the step phases' durations decision variables (Ipopt only: ``auto`` routes the
    problem to it). Off: the timing of ``[gait]``, and exactly the fixed-timing NLP."""
    step_period_min: float = _num(0.5, "s", gt=0.0)
    """Shortest step period: takeoff + single support + landing [s]."""
    step_period_max: float = _num(2.0, "s", gt=0.0)
    """Longest step period [s]."""
    takeoff_min: float = _num(0.05, "s", gt=0.0)
    """Shortest takeoff double support (after the step starts) [s]."""
    takeoff_max: float = _num(0.5, "s", gt=0.0)
    """Longest takeoff double support [s]."""
    landing_min: float = _num(0.05, "s", gt=0.0)
    """Shortest landing double support (before the step ends) [s]."""
    landing_max: float = _num(0.5, "s", gt=0.0)
    """Longest landing double support [s]."""
    single_support_min: float = _num(0.1, "s", gt=0.0)
    """Shortest single support (the swing) [s]; > 0 so every swing keeps its nodes apart."""


@dataclass(frozen=True)
class HeelToe:
    """Rolling feet in double support: toe-off and heel strike (seed 001 eqs. 15-19).

    The rear foot rolls about its toe edge from the heel-off, ``heel_off_fraction`` x
    min(takeoff, landing) after the step starts, until it lifts off at ``takeoff``, reaching
    ``toe_off_angle``; the swing foot lands on its heel edge, toes up by
    ``heel_strike_angle``, and is flat again that fraction before the step ends. Its
    support is then that edge, the double-support polygon the hull of the edge and the other
    sole; the ankle rises and moves as the roll carries it (what the stability circle and
    the whole-body IK read), and the swing follows seed 001's consistent path between the
    two rolls. Single support stays flat.
    """

    enabled: bool = False
    """Roll the feet. Off: every foot in contact is flat."""
    toe_off_angle: float = _num(15.0, "deg", gt=0.0, le=60.0)
    """Foot pitch at lift-off, heel up (phi_take of seed 001; 15 deg in its section IV)
    [deg]."""
    heel_strike_angle: float = _num(15.0, "deg", gt=0.0, le=60.0)
    """Foot pitch at touch-down, toes up (phi_land of seed 001; 15 deg in section IV)
    [deg]."""
    heel_off_fraction: float = _num(0.5, "1", ge=0.0, lt=1.0)
    """Heel-off time after the step start, and foot-flat time before the step end, as a
    fraction of min(gait.takeoff, gait.landing) (seed 001's t_p, which the paper leaves
    open): 0 rolls through the whole double support, values near 1 only briefly."""

    def heel_off(self, gait: Gait) -> float:
        """t_p [s]: heel-off after the step start, foot-flat before its end."""
        return self.heel_off_fraction * min(gait.takeoff, gait.landing)


@dataclass(frozen=True)
class Gait:
    """Timing and footholds.

    Each step lasts ``step_period``: double support for ``takeoff``, single support, then
    double support for the last ``landing`` seconds (seed 001 Fig. 4).
    """

    n_steps: int = field(default=4, metadata={"ge": 1, "le": 1000})
    """Number of steps."""
    step_length: float = _num(0.2, "m")
    """Distance between consecutive footholds along x [m] (2B in seed 001)."""
    step_width: float = _num(0.2, "m", gt=0.0)
    """Lateral distance between the left and right footholds [m] (2A in seed 001)."""
    step_period: float = _num(1.0, "s", gt=0.0)
    """T: duration of one step [s]."""
    takeoff: float = _num(0.1, "s", ge=0.0)
    """t_d: time after the step start at which the swing foot leaves the ground [s]."""
    landing: float = _num(0.1, "s", ge=0.0)
    """t_c: time before the step end at which the swing foot lands [s]."""
    D: float = _num(0.0, "m")
    """Vertical CoM amplitude [m]: c_z = c_z0 + D (1 - cos(2 pi tau / T)) (seed 001 eq. 14,
    corrected), so the CoM rises from c_z0 to c_z0 + 2 D at mid-step. The initial value when
    ``constraints.com_height.D_free``."""
    standing_start: float = _num(0.0, "s", ge=0.0)
    """Double-support standing time before the first step [s]."""
    standing_end: float = _num(0.0, "s", ge=0.0)
    """Double-support standing time after the last step [s]."""
    first_swing: Side = Side.LEFT
    """Which foot swings first."""
    initial_stance: InitialStance = InitialStance.STAGGERED
    """How the feet stand before the first step."""
    swing_height: float = _num(0.05, "m", ge=0.0)
    """Peak clearance of the swing ankle above its standing height [m]."""
    heel_toe: HeelToe = field(default_factory=HeelToe)
    """Rolling feet: heel strike and toe-off in double support (off: flat feet)."""
    footsteps: Footsteps = field(default_factory=Footsteps)
    """Footholds chosen by the NLP (off by default)."""
    timing: Timing = field(default_factory=Timing)
    """Phase durations chosen by the NLP (off by default)."""
    speed: float | None = field(default=None, metadata={"unit": "m/s", "gt": 0.0})
    """Target average walking speed with free footholds or timing [m/s]: the advance of the mean of
    the last two footholds over the first two, divided by the walking time
    ``n_steps x step_period`` (the chosen steps' periods with ``gait.timing.optimise``);
    ``objective.speed`` weighs the squared error. Default (none): no speed term. Needs
    ``gait.footsteps.optimise`` or ``gait.timing.optimise`` (fixed footholds and timing fix
    the speed)."""


@dataclass(frozen=True)
class Environment:
    """The world."""

    gravity: float = _num(9.81, "m/s^2", gt=0.0)
    """Magnitude g of the gravitational acceleration (0, 0, -g) [m/s^2]."""


@dataclass(frozen=True)
class DynamicsConstraint:
    """Point-mass ZMP relation (c_xy - p)(g + c_z'') = c_z c_xy'' (seed 001 eq. 3)."""

    enabled: bool = True
    """Impose the relation at every node. Off only for diagnosis."""


@dataclass(frozen=True)
class ZmpConstraint:
    """ZMP inside the support polygon: the stance sole, or the convex hull of both soles."""

    enabled: bool = True
    """Impose the support polygon."""
    margin: float = _num(0.01, "m", ge=0.0)
    """Distance the ZMP keeps from every polygon edge [m]."""


@dataclass(frozen=True)
class StabilityCircleConstraint:
    """Hip-to-ankle distance of each stance leg in the annulus [r_min, r_max] (seed 000)."""

    enabled: bool = True
    """Impose the annulus and the hip flexion range on every leg in contact."""
    margin: float = _num(0.005, "m", ge=0.0)
    """Distance the hip keeps from both circles of the annulus [m]."""
    hip_angle: bool = True
    """Also bound the hip flexion angle by the robot's hip range of motion."""


@dataclass(frozen=True)
class SwingReachConstraint:
    """Hip-to-ankle distance of each swing leg in the same annulus, along its ankle path."""

    enabled: bool = True
    """Impose the annulus (and the hip flexion range) on every leg off the ground, so that
    the whole-body model can follow the swing (``optgait.nlp.constraints.swing_reach``)."""
    margin: float = _num(0.005, "m", ge=0.0)
    """Distance the hip keeps from both circles of the annulus while the leg swings [m]."""
    hip_angle: bool = True
    """Also bound the swing leg's hip flexion angle by the robot's hip range of motion."""


@dataclass(frozen=True)
class FrictionConstraint:
    """Friction cone on the resultant ground force m (c'' + g e_z)."""

    enabled: bool = True
    """Impose |F_t| <= (mu - margin) F_n and F_n >= min_normal_force."""
    mu: float = _num(0.7, "1", gt=0.0)
    """Static friction coefficient."""
    margin: float = _num(0.0, "1", ge=0.0)
    """Reduction of mu used by the constraint (a safety factor)."""
    min_normal_force: float = _num(1.0, "N", ge=0.0)
    """Smallest total normal force [N]: keeps both feet from leaving the ground."""


@dataclass(frozen=True)
class ComHeightConstraint:
    """Vertical CoM follows the sinusoid of seed 001 eq. 14 (corrected)."""

    enabled: bool = True
    """Impose the sinusoid at every node. Off: c_z is free."""
    D_free: bool = False
    """Make the amplitude D a decision variable in [D_min, D_max]."""
    D_min: float = _num(0.0, "m")
    """Lower bound of D when free [m]."""
    D_max: float = _num(0.05, "m")
    """Upper bound of D when free [m]."""


@dataclass(frozen=True)
class BoundaryConstraint:
    """Boundary conditions."""

    enabled: bool = True
    """Impose the boundary conditions."""
    kind: BoundaryKind = BoundaryKind.REST_TO_REST
    """Rest-to-rest (seed 002) or periodic (seed 001)."""


@dataclass(frozen=True)
class Constraints:
    """Constraint families; each can be switched off and has its margin."""

    dynamics: DynamicsConstraint = field(default_factory=DynamicsConstraint)
    zmp: ZmpConstraint = field(default_factory=ZmpConstraint)
    stability_circle: StabilityCircleConstraint = field(default_factory=StabilityCircleConstraint)
    swing_reach: SwingReachConstraint = field(default_factory=SwingReachConstraint)
    friction: FrictionConstraint = field(default_factory=FrictionConstraint)
    com_height: ComHeightConstraint = field(default_factory=ComHeightConstraint)
    boundary: BoundaryConstraint = field(default_factory=BoundaryConstraint)


@dataclass(frozen=True)
class Objective:
    """Weights of the objective terms; each term is integrated over time."""

    zmp_reference: ZmpReference = ZmpReference.SUPPORT_CENTRE
    """Which reference the ZMP tracking term follows."""
    zmp_tracking: float = _num(1.0, "1/(m^2 s)", ge=0.0)
    """Weight of |p - p_ref|^2. Larger: the ZMP follows the reference more closely."""
    jerk: float = _num(1e-6, "s^5/m^2", ge=0.0)
    """Weight of |c'''|^2. Larger: smoother CoM, ZMP further from its reference."""
    ankle_torque: float = _num(0.0, "1/(N^2 m^2 s)", ge=0.0)
    """Weight of the ankle-torque proxy (F_n |p - ankle|)^2 with the load shared between the
    ankles across double support."""
    zmp_margin: float = _num(0.0, "1/(m s)", ge=0.0)
    """Weight of the reward for ZMP distance beyond the required margin (pushes the ZMP
    towards the inside of the support polygon)."""
    stability_margin: float = _num(0.0, "1/(m s)", ge=0.0)
    """Weight of the reward for stance-leg reach beyond the stability circle's margin: the
    hip-to-ankle distance of every leg in contact kept this much further inside the
    annulus, the smallest over the legs at each node (a slack variable per node, like
    ``zmp_margin``). Larger: the hips stay nearer the middle of the legs' reach, which
    free footholds can give. Ipopt only (``auto`` routes the problem to it)."""
    step_regularity: float = _num(1.0, "1/m^2", ge=0.0)
    """Weight of the squared change of step length and width from one step to the next
    (free footholds only; the nominal steps are all equal, so it is 0 there). Larger:
    steps of one length and width; 0: the NLP may take one short step and one long."""
    speed: float = _num(100.0, "s^2/m^2", ge=0.0)
    """Weight of (v - gait.speed)^2, v the average speed of the chosen footholds (read only
    with ``gait.speed``). Larger: the footholds follow the target speed more closely."""
    total_time: float = _num(0.0, "1/s", ge=0.0)
    """Weight of the motion's total duration [1/s] (read only with ``gait.timing.optimise``;
    the standing phases count but are fixed, so it weighs the walking time). Larger: quicker
    steps; on the bundled free-steps walk the other terms are about 1e-4, so weights of 1e-4
    to 1e-3 trade against them (docs/problems.md)."""
    timing_regularity: float = _num(0.0, "1/s^2", ge=0.0)
    """Weight of the squared change of each phase's duration (takeoff, single support,
    landing) from one step to the next (read only with ``gait.timing.optimise``). Larger:
    steps of one timing; 0: each step its own."""


@dataclass(frozen=True)
class Discretisation:
    """Time grid."""

    dt: float = _num(0.01, "s", gt=0.0)
    """Target node spacing [s]; the grid is uniform and spans the whole motion exactly."""


@dataclass(frozen=True)
class Solver:
    """Solver options."""

    name: SolverName = SolverName.AUTO
    """NLP solver: 'auto' (banded with Ipopt as fallback), 'ipopt', 'fatrop' or 'banded' (the
    last two take subsets, see ``SolverName``)."""
    linear_solver: LinearSolver = LinearSolver.MUMPS
    """Ipopt linear solver."""
    max_iter: int = field(default=300, metadata={"ge": 1})
    """Iteration limit."""
    max_wall_time: float = _num(600.0, "s", gt=0.0)
    """Wall-time limit of one solve [s]; an infeasible problem can otherwise take minutes at
    fine grids before Ipopt gives up. Ipopt only: fatrop 1.1.8 has no such limit (it stops
    at ``max_iter``)."""
    tol: float = _num(1e-7, "1", gt=0.0)
    """Convergence tolerance (Ipopt's ``tol``, fatrop's ``tol``)."""
    print_level: int = field(default=0, metadata={"ge": 0, "le": 12})
    """Solver print level (0: silent)."""
    warm_start: WarmStart = WarmStart.LIP
    """Initial guess."""
    coarse_dt: float = _num(0.02, "s", ge=0.0)
    """``solver.name = 'banded'`` only: on a grid at least eight times finer than this, the
    problem is first solved on a coarser grid (a whole number of fine intervals near this
    step that divides the walk; without one, no coarse start) and the fine solve starts
    from that solution, refined exactly onto the fine grid, instead of the closed-form
    guess; 0 turns it off. Ignored when an initial guess is given (``--warm-start``)."""
    compile: bool = True
    """``solver.name = 'banded'`` only: compile its node functions and its banded LDL^T with
    the system C compiler (once per machine, cached under ``$OPTGAIT_CACHE_DIR`` or
    ``~/.cache/optgait``); false, or no compiler, leaves the functions interpreted by CasADi,
    several times slower, and factorises by LAPACK (banded Cholesky and LU)."""


@dataclass(frozen=True)
class WholeBody:
    """Whole-body verification and the correction loop.

    Read when ``robot.model`` names a model and the gait is verified.
    """

    correction_iterations: int = field(default=8, metadata={"ge": 0, "le": 50})
    """Re-solves of the whole-body correction loop (``optgait.correct``): after each solve
    the whole-body ZMP minus the point-mass ZMP at every node shifts the support polygons
    and the ZMP reference of the next solve (and the model's hips replace ``com - offset``
    in the reach rows, see ``correct_hips``), so that the constraints hold for the whole
    body. 0: plan once and verify (no correction)."""
    correction_tol: float = _num(0.0005, "m", gt=0.0)
    """The loop stops when the corrections change by less than this at every node [m]; the
    whole-body ZMP (and hips) are then within this distance of the planned (corrected)
    ones."""
    correct_hips: bool = True
    """Also feed back the model's hip positions: the stability circle and the swing reach
    then keep the model's own hips (not ``com - offset``) within the legs' reach."""
    com_deviation: float = _num(0.01, "m", gt=0.0)
    """Largest distance, horizontal or vertical, of the whole-body CoM from the planned CoM
    that the verdict accepts [m] (a model with a balance weight lets its CoM height drift)."""


@dataclass(frozen=True)
class GaitProblem:
    """A complete gait design problem."""

    name: str = "gait"
    """Short name used in reports."""
    description: str = ""
    """Free text."""
    robot: Robot = field(default_factory=Robot)
    foot: Foot = field(default_factory=Foot)
    gait: Gait = field(default_factory=Gait)
    environment: Environment = field(default_factory=Environment)
    constraints: Constraints = field(default_factory=Constraints)
    objective: Objective = field(default_factory=Objective)
    discretisation: Discretisation = field(default_factory=Discretisation)
    solver: Solver = field(default_factory=Solver)
    wholebody: WholeBody = field(default_factory=WholeBody)

    def to_dict(self) -> dict[str, Any]:
        """The resolved problem as plain TOML/JSON-compatible values (enums as strings)."""
        return _to_plain(self)

    def replace(self, overrides: dict[str, Any], source: str = "--set") -> GaitProblem:
        """A copy with dotted-key overrides applied and the result validated again."""
        raw = self.to_dict()
        for key, value in overrides.items():
            _set_path(raw, key, value, source)
        return problem_from_dict(raw, source)


# --------------------------------------------------------------------------------------
# Derived quantities shared by validation, the NLP and the checks


def annulus(robot: Robot) -> tuple[float, float]:
    """[r_min, r_max] of the stability circle from link lengths and the knee range [m].

    The hip-to-ankle distance of a two-link leg with knee flexion theta is
    sqrt(l1^2 + l2^2 + 2 l1 l2 cos theta) (law of cosines, seed 000 eq. 15 with the
    knee angle measured from the straight leg). The pure annulus of seed 000 eq. 27 is the
    case of an unlimited knee (0 to 180 degrees).
    """
    l1, l2 = robot.thigh_length, robot.shank_length

    def reach(theta_deg: float) -> float:
        c = math.cos(math.radians(theta_deg))
        return math.sqrt(max(l1 * l1 + l2 * l2 + 2.0 * l1 * l2 * c, 0.0))

    return reach(robot.knee_flexion_max), reach(robot.knee_flexion_min)


MAX_SOLE_VERTICES = 4
"""Vertices of an explicit sole: the hull of two soles must fit ``geometry.MAX_EDGES``."""


def sole_polygon(foot: Foot, side: Side) -> list[tuple[float, float]]:
    """Sole vertices relative to the ankle, counter-clockwise [m]. Outer is +y on the left.

    ``foot.vertices`` when given (mirrored for the right foot, the order reversed so that it
    stays counter-clockwise), else the rectangle's corners.
    """
    if foot.vertices is not None:
        if side is Side.LEFT:
            return [(float(x), float(y)) for x, y in foot.vertices]
        return [(float(x), -float(y)) for x, y in reversed(foot.vertices)]
    y_lo, y_hi = (-foot.inner, foot.outer) if side is Side.LEFT else (-foot.outer, foot.inner)
    return [(-foot.heel, y_lo), (foot.toe, y_lo), (foot.toe, y_hi), (-foot.heel, y_hi)]


# --------------------------------------------------------------------------------------
# Loading


def load_problem(path: str | Path, overrides: dict[str, Any] | None = None) -> GaitProblem:
    """Load and validate a problem file, applying ``--set`` style dotted overrides.

    An empty file (no key at all: zero bytes, or only comments and whitespace) is refused.
    """
    path = Path(path)
    source = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ProblemError(source, "", "no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ProblemError(source, "", f"cannot read the file ({exc})") from None
    try:
        raw = tomllib.loads(text)
    except (tomllib.TOMLDecodeError, ValueError, RecursionError) as exc:
        raise ProblemError(source, "", f"not valid TOML ({exc})") from None
    if not raw:  # a truncated or unsaved file, not a request for the default problem
        raise ProblemError(source, "", "empty problem file (no key: zero bytes or only "
                           "comments and whitespace); was it saved? Set at least one field")
    for key, value in (overrides or {}).items():
        _set_path(raw, key, value, "--set")
    _resolve_urdf_path(raw, path.parent)
    try:
        return problem_from_dict(raw, source)
    except ProblemError as exc:
        # the override that made the value bad, or one of those a joint check read
        given = overrides or {}
        named = [key for key in dict.fromkeys((exc.field, *exc.inputs)) if key in given]
        if named:
            raise ProblemError("--set " + ", --set ".join(f"{key}={given[key]!r}"
                                                          for key in named),
                               exc.field, exc.message, exc.inputs) from None
        raise


def _resolve_urdf_path(raw: dict[str, Any], folder: Path) -> None:
    """Make a relative ``robot.urdf`` relative to the problem file's folder (in place)."""
    robot = raw.get("robot")
    if isinstance(robot, dict) and isinstance(robot.get("urdf"), str) and robot["urdf"] \
            and "\0" not in robot["urdf"] and not Path(robot["urdf"]).is_absolute():
        robot["urdf"] = str(folder / robot["urdf"])


def parse_override(text: str) -> tuple[str, Any]:
    """Parse ``key.path=value``; the value is read as a TOML value, else as a bare string."""
    if "=" not in text:
        raise ProblemError("--set", text, "expected KEY=VALUE, e.g. gait.step_length=0.3")
    key, _, value_text = text.partition("=")
    key = key.strip()
    value_text = value_text.strip()
    if not key:
        raise ProblemError("--set", text, "the key before '=' is empty")
    if "\n" in text or "\r" in text:
        raise ProblemError("--set", repr(text), "must be a single line")
    try:
        value = tomllib.loads(f"v = {value_text}")["v"]
    except (tomllib.TOMLDecodeError, ValueError, RecursionError):
        value = value_text
    return key, value


def problem_from_dict(raw: dict[str, Any], source: str = "<dict>") -> GaitProblem:
    """Build and validate a :class:`GaitProblem` from nested plain values."""
    problem = _build(GaitProblem, raw, source, "")
    validate(problem, source)
    return problem


def _set_path(raw: dict[str, Any], key: str, value: Any, source: str) -> None:
    parts = key.split(".")
    cls: Any = GaitProblem
    node = raw
    for i, part in enumerate(parts):
        names = {f.name: f for f in dataclasses.fields(cls)}
        prefix = ".".join(parts[:i])
        if part not in names:
            raise ProblemError(source, key, _unknown_key_message(part, list(names), prefix))
        hint = typing.get_type_hints(cls)[part]
        if i == len(parts) - 1:
            if dataclasses.is_dataclass(hint):
                raise ProblemError(source, key, "is a section; set one of its fields")
            node[part] = value
            return
        if not dataclasses.is_dataclass(hint):
            raise ProblemError(source, key, f"'{prefix + '.' if prefix else ''}{part}' is a value, "
                               "not a section")
        child = node.setdefault(part, {})
        if not isinstance(child, dict):
            raise ProblemError(source, ".".join(parts[: i + 1]), "must be a table")
        node = child
        cls = hint


def _unknown_key_message(name: str, valid: list[str], prefix: str) -> str:
    close = difflib.get_close_matches(name, valid, n=1, cutoff=0.5)
    where = f"in [{prefix}]" if prefix else "at the top level"
    hint = f"; did you mean '{close[0]}'?" if close else ""
    return f"unknown key {name!r} {where}{hint} (valid: {', '.join(sorted(valid))})"


def _build(cls: Any, raw: Any, source: str, prefix: str) -> Any:
    if not isinstance(raw, dict):
        raise ProblemError(source, prefix or "<top>", f"must be a table, got {_type_name(raw)}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    for key in raw:
        if key not in fields:
            raise ProblemError(source, _join(prefix, str(key)),
                               _unknown_key_message(str(key), list(fields), prefix))
    values: dict[str, Any] = {}
    for name, f in fields.items():
        if name not in raw:
            continue
        path = _join(prefix, name)
        hint = hints[name]
        if dataclasses.is_dataclass(hint):
            values[name] = _build(hint, raw[name], source, path)
        else:
            values[name] = _convert(hint, raw[name], f.metadata, source, path)
    return cls(**values)


def _join(prefix: str, name: str) -> str:
    return f"{prefix}.{name}" if prefix else name


def _type_name(value: Any) -> str:
    names = {bool: "a boolean", int: "an integer", float: "a number", str: "a string",
             dict: "a table", list: "an array"}
    return names.get(type(value), type(value).__name__)


_NON_FINITE = ("nan", "inf", "infinity")
"""Spellings of a non-finite number, whatever their case and sign."""


def _convert(hint: Any, value: Any, meta: Any, source: str, path: str) -> Any:
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(hint) if a is not type(None)]
        # TOML has no null: `--set key=none` restores an optional field's default (none)
        if value is None or (args[0] is not str and isinstance(value, str)
                             and value.strip().lower() == "none"):
            return None
        try:
            return _convert(args[0], value, meta, source, path)
        except ProblemError as exc:
            if args[0] is str:
                raise
            raise ProblemError(exc.source, exc.field, exc.message + " (or none, for no value: "
                               "--set " + path + "=none)") from None
    if isinstance(hint, type) and issubclass(hint, enum.Enum):
        allowed = [m.value for m in hint]
        if not isinstance(value, str) or value not in allowed:
            raise ProblemError(source, path, f"got {value!r}; allowed: "
                               + ", ".join(repr(a) for a in allowed))
        return hint(value)
    if hint is bool:
        if not isinstance(value, bool):
            raise ProblemError(source, path, f"must be true or false, got {_type_name(value)}")
        return value
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ProblemError(source, path, f"must be an integer, got {_type_name(value)}")
        if abs(value) > 2**53:
            raise ProblemError(source, path, f"must be an integer of at most 2^53 in size, got "
                               f"one with {len(str(abs(value)))} digits")
        _check_range(float(value), meta, source, path)
        return value
    if hint is float:
        if isinstance(value, str) and value.strip().lstrip("+-").lower() in _NON_FINITE:
            # "NaN" or "Inf" is no TOML number (TOML spells them nan, inf), but meant as one
            raise ProblemError(source, path, f"must be finite, got {value.strip()}")
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ProblemError(source, path, f"must be a number, got {_type_name(value)}")
        try:
            number = float(value)
        except OverflowError:
            raise ProblemError(source, path, "is too large to be a float") from None
        if not math.isfinite(number):
            raise ProblemError(source, path, f"must be finite, got {number}")
        _check_range(number, meta, source, path)
        return number
    if hint is str:
        if not isinstance(value, str):
            raise ProblemError(source, path, f"must be a string, got {_type_name(value)}")
        return value
    if origin is tuple:  # a list of points, e.g. foot.vertices = [[x, y], ...]
        return _convert_points(value, meta, source, path)
    raise TypeError(f"unsupported field type {hint!r} for {path}")  # pragma: no cover


def _convert_points(value: Any, meta: Any, source: str,
                    path: str) -> tuple[tuple[float, float], ...]:
    """A list of [x, y] pairs of finite numbers (``foot.vertices``)."""
    if not isinstance(value, (list, tuple)):
        raise ProblemError(source, path, f"must be an array of [x, y] points, got "
                           f"{_type_name(value)}")
    points = []
    for i, point in enumerate(value):
        if not isinstance(point, (list, tuple)) or len(point) != 2:
            raise ProblemError(source, path, f"point {i} must be an array [x, y] of two "
                               f"numbers, got {point!r}")
        points.append(tuple(_convert(float, c, meta, source, f"{path}[{i}]") for c in point))
    return tuple((float(x), float(y)) for x, y in points)


def _check_range(value: float, meta: Any, source: str, path: str) -> None:
    unit = meta.get("unit", "")
    unit_text = f" {unit}" if unit and unit != "1" else ""
    tests = [("gt", lambda b: value > b, ">"), ("ge", lambda b: value >= b, ">="),
             ("lt", lambda b: value < b, "<"), ("le", lambda b: value <= b, "<=")]
    for key, ok, symbol in tests:
        if key in meta and not ok(meta[key]):
            raise ProblemError(source, path, f"must be {symbol} {meta[key]:g}{unit_text}, "
                               f"got {value:g}")


def _to_plain(obj: Any) -> Any:
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: _to_plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)
                if getattr(obj, f.name) is not None}
    if isinstance(obj, enum.Enum):
        return obj.value
    if isinstance(obj, tuple):  # foot.vertices: lists, as in TOML
        return [_to_plain(x) for x in obj]
    return obj


# --------------------------------------------------------------------------------------
# Consistency checks across fields


def total_duration(problem: GaitProblem) -> float:
    """Duration of the whole motion [s]."""
    g = problem.gait
    return g.standing_start + g.n_steps * g.step_period + g.standing_end


MAX_NODES = 200_000


def validate(problem: GaitProblem, source: str = "<problem>") -> None:
    """Check combinations of fields that single-field ranges cannot express."""
    robot, foot, gait = problem.robot, problem.foot, problem.gait
    cons = problem.constraints

    if foot.vertices is not None:
        _validate_vertices(foot, source)
        inradius = _centroid_clearance(foot.vertices)
        if cons.zmp.enabled and cons.zmp.margin >= inradius:
            raise ProblemError(source, "constraints.zmp.margin",
                               f"{cons.zmp.margin:g} m leaves no area of the sole polygon "
                               f"foot.vertices; must be < {inradius:g} m (the distance of its "
                               "centroid from its nearest edge)")
    if foot.heel + foot.toe <= 0.0:
        raise ProblemError(source, "foot.toe", "the sole has no length: foot.heel + foot.toe "
                           "must be > 0 m")
    if foot.inner + foot.outer <= 0.0:
        raise ProblemError(source, "foot.outer", "the sole has no width: foot.inner + "
                           "foot.outer must be > 0 m")
    half_size = 0.5 * min(foot.heel + foot.toe, foot.inner + foot.outer)
    if cons.zmp.enabled and cons.zmp.margin >= half_size and foot.vertices is None:
        raise ProblemError(source, "constraints.zmp.margin",
                           f"{cons.zmp.margin:g} m leaves no area of the sole; must be < "
                           f"{half_size:g} m (half the sole's smaller dimension)")
    if gait.takeoff + gait.landing >= gait.step_period:
        raise ProblemError(source, "gait.landing",
                           f"double support gait.takeoff + gait.landing = "
                           f"{gait.takeoff + gait.landing:g} s does not fit in gait.step_period "
                           f"= {gait.step_period:g} s (single support needs time)")
    if robot.knee_flexion_min >= robot.knee_flexion_max:
        raise ProblemError(source, "robot.knee_flexion_max",
                           f"must be > robot.knee_flexion_min ({robot.knee_flexion_min:g} deg)")
    if cons.stability_circle.enabled and cons.stability_circle.hip_angle and \
            robot.knee_flexion_min < 1.0:
        raise ProblemError(source, "robot.knee_flexion_min",
                           f"{robot.knee_flexion_min:g} deg lets the knee lock straight, where "
                           "the hip angle of constraints.stability_circle.hip_angle changes "
                           "infinitely fast with the leg length; use >= 1 deg (5 deg is "
                           "typical of stance) or set hip_angle = false")
    _validate_robot_model(robot, source)
    if robot.hip_flexion_min >= robot.hip_flexion_max:
        raise ProblemError(source, "robot.hip_flexion_max",
                           f"must be > robot.hip_flexion_min ({robot.hip_flexion_min:g} deg)")
    if cons.friction.enabled and cons.friction.margin >= cons.friction.mu:
        raise ProblemError(source, "constraints.friction.margin",
                           f"must be < constraints.friction.mu ({cons.friction.mu:g})")
    height = cons.com_height
    if height.D_min > height.D_max:
        raise ProblemError(source, "constraints.com_height.D_max",
                           f"must be >= constraints.com_height.D_min ({height.D_min:g} m)")
    if height.enabled and height.D_free and not height.D_min <= gait.D <= height.D_max:
        raise ProblemError(source, "gait.D",
                           f"{gait.D:g} m is outside [constraints.com_height.D_min, D_max] = "
                           f"[{height.D_min:g}, {height.D_max:g}] m")
    if cons.boundary.enabled and cons.boundary.kind is BoundaryKind.PERIODIC and (
            gait.standing_start > 0.0 or gait.standing_end > 0.0):
        raise ProblemError(source, "constraints.boundary.kind",
                           "'periodic' needs gait.standing_start = gait.standing_end = 0 s")
    if cons.boundary.enabled and cons.boundary.kind is BoundaryKind.PERIODIC and \
            gait.initial_stance is not InitialStance.STAGGERED:
        raise ProblemError(source, "gait.initial_stance",
                           "'periodic' needs 'staggered': only then do the footholds at the end "
                           "repeat those at the start shifted by the walk")
    if problem.objective.zmp_reference is ZmpReference.HUMAN_LIKE and gait.takeoff <= 0.0:
        raise ProblemError(source, "gait.takeoff",
                           "must be > 0 s with objective.zmp_reference = 'human_like' (seed 001 "
                           "eqs. 1-2 divide by t_d)")
    if gait.step_width < 2.0 * foot.inner:
        raise ProblemError(source, "gait.step_width",
                           f"{gait.step_width:g} m makes the soles overlap: their inner edges "
                           f"need >= 2 x foot.inner = {2.0 * foot.inner:g} m")
    if gait.heel_toe.enabled and gait.footsteps.optimise:  # before either's own details
        raise ProblemError(source, "gait.footsteps.optimise",
                           "cannot be combined with gait.heel_toe.enabled yet: the support "
                           "polygon of free footholds is built from flat soles (a rolling "
                           "foot's edge is not); set one of them to false")
    if gait.heel_toe.enabled and gait.timing.optimise:
        raise ProblemError(source, "gait.timing.optimise",
                           "cannot be combined with gait.heel_toe.enabled yet: the rolls are "
                           "timed by the nominal phases; set one of them to false")
    if gait.heel_toe.enabled:
        _validate_heel_toe(problem, source)
    phases = [d for d in (gait.takeoff, gait.landing,
                          gait.step_period - gait.takeoff - gait.landing) if d > 0.0]
    if problem.discretisation.dt > 0.5 * min(phases):
        raise ProblemError(source, "discretisation.dt",
                           f"{problem.discretisation.dt:g} s is too coarse for the shortest "
                           f"contact phase ({min(phases):g} s): every phase needs at least two "
                           f"intervals, dt <= {0.5 * min(phases):g} s")
    nodes = total_duration(problem) / problem.discretisation.dt
    if nodes < 4:
        raise ProblemError(source, "discretisation.dt",
                           f"{problem.discretisation.dt:g} s gives fewer than 4 nodes over the "
                           f"{total_duration(problem):g} s motion")
    if nodes > MAX_NODES:
        raise ProblemError(source, "discretisation.dt",
                           f"{problem.discretisation.dt:g} s gives {nodes:.0f} nodes; at most "
                           f"{MAX_NODES} are allowed")
    _validate_reach(problem, source)
    _validate_footsteps(problem, source)
    _validate_timing(problem, source)
    if problem.solver.name is SolverName.FATROP:
        refused = fatrop_unsupported(problem)
        if refused is not None:
            raise ProblemError(source, *refused)
    if problem.solver.name is SolverName.BANDED:
        refused = banded_unsupported(problem)
        if refused is not None:
            raise ProblemError(source, *refused)


def _first_of(reasons: list[tuple[str, str]]) -> tuple[str, str] | None:
    """The first refusal, its message naming the other fields refused as well (or None)."""
    if not reasons:
        return None
    field, message = reasons[0]
    if len(reasons) > 1:
        message += "; also refused: " + ", ".join(name for name, _ in reasons[1:])
    return field, message


def fatrop_unsupported(problem: GaitProblem) -> tuple[str, str] | None:
    """The field and the reason ``solver.name = 'fatrop'`` cannot solve ``problem``, or None.

    fatrop 1.1.8 (CasADi 3.8.2) stalls on the CoM-height rows, a state equality at every
    node, and the periodic boundary couples the first stage to the last, which its
    stage-wise form cannot take (details in ``optgait/nlp/fatrop.py``).
    """
    cons = problem.constraints
    reasons: list[tuple[str, str]] = []
    if problem.gait.footsteps.optimise:
        reasons.append((
            "gait.footsteps.optimise",
            "must be false with solver.name = 'fatrop' (free footholds are global "
            "variables that couple many stages); use solver.name = 'ipopt' or 'auto'"))
    if problem.gait.timing.optimise:
        reasons.append((
            "gait.timing.optimise",
            "must be false with solver.name = 'fatrop' (free phase durations are global "
            "variables that couple many stages); use solver.name = 'ipopt' or 'auto'"))
    if cons.com_height.enabled:
        reasons.append((
            "constraints.com_height.enabled",
            "must be false with solver.name = 'fatrop' (fatrop stalls on a state "
            "equality at every node); use solver.name = 'ipopt' for a prescribed CoM "
            "height"))
    if cons.boundary.enabled and cons.boundary.kind is BoundaryKind.PERIODIC:
        reasons.append((
            "constraints.boundary.kind",
            "'periodic' couples the first node to the last, which solver.name = 'fatrop' "
            "cannot take; use 'rest_to_rest' or solver.name = 'ipopt'"))
    return _first_of(reasons)


def banded_unsupported(problem: GaitProblem) -> tuple[str, str] | None:
    """The field and the reason ``solver.name = 'banded'`` cannot solve ``problem``, or None.

    The spline form eliminates the CoM height, so it must be prescribed, and it defines the
    ZMP by the ZMP relation, which must therefore be imposed (``optgait/nlp/banded.py``).
    """
    cons = problem.constraints
    reasons: list[tuple[str, str]] = []
    if problem.objective.stability_margin > 0.0 and cons.stability_circle.enabled:
        reasons.append((
            "objective.stability_margin",
            "must be 0 with solver.name = 'banded' (its reach slack is a variable the "
            "spline form does not carry); use solver.name = 'auto' or 'ipopt'"))
    if problem.gait.footsteps.optimise:
        reasons.append((
            "gait.footsteps.optimise",
            "must be false with solver.name = 'banded' (free footholds are global "
            "variables read by every node in contact, a border its banded form does not "
            "take); use solver.name = 'auto' or 'ipopt'"))
    if problem.gait.timing.optimise:
        reasons.append((
            "gait.timing.optimise",
            "must be false with solver.name = 'banded' (free phase durations set every "
            "node's time step, which its uniform spline form fixes); use solver.name = "
            "'auto' or 'ipopt'"))
    if not cons.com_height.enabled:
        reasons.append((
            "constraints.com_height.enabled",
            "must be true with solver.name = 'banded' (its spline form needs the CoM "
            "height prescribed); use solver.name = 'ipopt' for a free height"))
    if cons.com_height.D_free:
        reasons.append((
            "constraints.com_height.D_free",
            "must be false with solver.name = 'banded' (a free amplitude couples every "
            "node); use solver.name = 'ipopt'"))
    if not cons.dynamics.enabled:
        reasons.append((
            "constraints.dynamics.enabled",
            "must be true with solver.name = 'banded' (its spline form defines the ZMP by "
            "the ZMP relation); use solver.name = 'ipopt'"))
    return _first_of(reasons)


def sole_reach(foot: Foot) -> tuple[float, float]:
    """(l_f, l_b): how far the sole reaches ahead of and behind the ankle [m].

    The toe and heel edges a rolling foot pivots about (``gait.heel_toe``).
    """
    xs = [x for x, _ in sole_polygon(foot, Side.LEFT)]
    return max(xs), -min(xs)


def _validate_heel_toe(problem: GaitProblem, source: str) -> None:
    gait, foot, roll = problem.gait, problem.foot, problem.gait.heel_toe
    for name in ("takeoff", "landing"):
        if getattr(gait, name) <= 0.0:
            raise ProblemError(source, f"gait.{name}",
                               "must be > 0 s with gait.heel_toe.enabled: the feet roll in "
                               "double support")
    toe, heel = sole_reach(foot)
    if toe <= 0.0 or heel <= 0.0:
        raise ProblemError(source, "gait.heel_toe.enabled",
                           f"the sole must reach ahead of and behind the ankle to roll on its "
                           f"toe and heel edges (it reaches {toe:g} m ahead and {heel:g} m "
                           "behind)")
    dt = problem.discretisation.dt
    t_p = roll.heel_off(gait)
    shortest = min(gait.takeoff, gait.landing) - t_p
    if shortest < 2.0 * dt:
        most = max(0.0, 1.0 - 2.0 * dt / min(gait.takeoff, gait.landing))
        raise ProblemError(source, "gait.heel_toe.heel_off_fraction",
                           f"{roll.heel_off_fraction:g} leaves a roll of {shortest:.3g} s, "
                           f"shorter than two grid intervals (discretisation.dt = {dt:g} s): "
                           f"the pitch would jump between nodes; must be <= {most:.3g}")
    take, land = math.radians(roll.toe_off_angle), math.radians(roll.heel_strike_angle)
    z_take = foot.ankle_height * math.cos(take) + toe * math.sin(take)
    z_land = foot.ankle_height * math.cos(land) + heel * math.sin(land)
    needed = max(z_take, z_land) - foot.ankle_height
    if gait.swing_height < needed:
        raise ProblemError(source, "gait.swing_height",
                           f"{gait.swing_height:g} m is below the ankle's rise at toe-off or "
                           f"heel strike with gait.heel_toe ({needed:.4g} m): the swing would "
                           f"dip; must be >= {needed:.4g} m")


def _validate_vertices(foot: Foot, source: str) -> None:
    """``foot.vertices``: 3 or 4 points, convex, counter-clockwise, area > 0."""
    v = foot.vertices or ()
    name = "foot.vertices"
    if not 3 <= len(v) <= MAX_SOLE_VERTICES:
        raise ProblemError(source, name, f"needs 3 to {MAX_SOLE_VERTICES} vertices [x, y], got "
                           f"{len(v)}")
    n = len(v)
    area2 = sum(v[i][0] * v[(i + 1) % n][1] - v[(i + 1) % n][0] * v[i][1] for i in range(n))
    if abs(area2) <= 1e-12:
        raise ProblemError(source, name, "encloses no area (the vertices are collinear or "
                           "repeated); a sole polygon needs an area > 0 m^2")
    if area2 < 0.0:
        raise ProblemError(source, name, "is clockwise; list the vertices counter-clockwise "
                           "(x forward, y to the left, seen from above)")
    for i in range(n):
        (ax, ay), (bx, by), (cx, cy) = v[i], v[(i + 1) % n], v[(i + 2) % n]
        if (bx - ax) * (cy - by) - (by - ay) * (cx - bx) <= 1e-12:
            raise ProblemError(source, name, f"is not strictly convex at vertex {(i + 1) % n} "
                               f"({bx:g}, {by:g}); the sole polygon must be convex with no "
                               "collinear vertices")


def _centroid_clearance(vertices: tuple[tuple[float, float], ...]) -> float:
    """Distance of a convex counter-clockwise polygon's vertex centroid from its edges [m]."""
    n = len(vertices)
    cx = sum(x for x, _ in vertices) / n
    cy = sum(y for _, y in vertices) / n
    out = math.inf
    for i in range(n):
        (ax, ay), (bx, by) = vertices[i], vertices[(i + 1) % n]
        length = math.hypot(bx - ax, by - ay)
        out = min(out, ((bx - ax) * (cy - ay) - (by - ay) * (cx - ax)) / length)
    return out


def _validate_robot_model(robot: Robot, source: str) -> None:
    """``robot.urdf`` goes with ``robot.model = "urdf"``, and frame names are not empty."""
    if robot.model is RobotModel.URDF and not robot.urdf:
        raise ProblemError(source, "robot.urdf", "is required with robot.model = 'urdf' (the "
                           "path of the URDF file, relative to the problem file)")
    if robot.model is not RobotModel.URDF and robot.urdf is not None:
        raise ProblemError(source, "robot.urdf", f"is read only with robot.model = 'urdf', "
                           f"but robot.model is {robot.model.value!r}")
    for f in dataclasses.fields(RobotFrames):
        name = getattr(robot.frames, f.name)
        if isinstance(name, str) and not name.strip():
            raise ProblemError(source, f"robot.frames.{f.name}", "must name a frame, got an "
                               "empty string")


def _validate_footsteps(problem: GaitProblem, source: str) -> None:
    """``[gait.footsteps]``: ordered bounds, non-overlapping soles, a free foothold at all."""
    gait, steps = problem.gait, problem.gait.footsteps
    if gait.speed is not None and not steps.optimise and not gait.timing.optimise:
        raise ProblemError(source, "gait.speed", "needs gait.footsteps.optimise = true or "
                           "gait.timing.optimise = true (with fixed footholds and timing the "
                           "walk's speed is fixed by gait.step_length and gait.step_period); "
                           "or drop it (--set gait.speed=none)")
    if not steps.optimise:
        return
    periodic = (problem.constraints.boundary.enabled
                and problem.constraints.boundary.kind is BoundaryKind.PERIODIC)
    if periodic and gait.n_steps <= 2:
        raise ProblemError(source, "gait.footsteps.optimise",
                           f"a periodic walk of {gait.n_steps} step(s) has no free foothold "
                           "(its last foothold of each foot repeats the first); use n_steps "
                           ">= 3 or 'rest_to_rest'")
    if periodic and gait.speed is not None:
        raise ProblemError(source, "gait.speed",
                           "a periodic walk ends on its first footholds shifted by n_steps x "
                           "gait.step_length, so its average speed is fixed at "
                           f"{gait.step_length / gait.step_period:g} m/s whatever the footholds "
                           "between; drop gait.speed or use constraints.boundary.kind = "
                           "'rest_to_rest'")
    if steps.step_length_min > steps.step_length_max:
        raise ProblemError(source, "gait.footsteps.step_length_max",
                           f"must be >= gait.footsteps.step_length_min "
                           f"({steps.step_length_min:g} m), got {steps.step_length_max:g} m")
    width_min = step_width_min(problem)
    if steps.step_width_min is not None and width_min < 2.0 * problem.foot.inner:
        raise ProblemError(source, "gait.footsteps.step_width_min",
                           f"{width_min:g} m lets the soles overlap: their inner "
                           f"edges need >= 2 x foot.inner = {2.0 * problem.foot.inner:g} m")
    if width_min > steps.step_width_max:
        raise ProblemError(source, "gait.footsteps.step_width_max",
                           f"must be >= gait.footsteps.step_width_min "
                           f"({width_min:g} m), got {steps.step_width_max:g} m")


def _validate_timing(problem: GaitProblem, source: str) -> None:
    """``[gait.timing]``: each bound around its nominal value, a positive single support."""
    gait, timing = problem.gait, problem.gait.timing
    if not timing.optimise:
        return
    cons = problem.constraints
    if not (cons.boundary.enabled and cons.boundary.kind is BoundaryKind.REST_TO_REST):
        raise ProblemError(source, "gait.timing.optimise",
                           "needs constraints.boundary.enabled = true with kind = "
                           "'rest_to_rest' (the vertical spline's ends are at rest)")
    if problem.objective.zmp_reference is ZmpReference.HUMAN_LIKE:
        raise ProblemError(source, "gait.timing.optimise",
                           "cannot be combined with objective.zmp_reference = 'human_like' "
                           "(its closed form is timed by the nominal phases); use "
                           "'support_centre'")
    single = gait.step_period - gait.takeoff - gait.landing
    for name, nominal in (("step_period", gait.step_period), ("takeoff", gait.takeoff),
                          ("landing", gait.landing)):
        low, high = getattr(timing, f"{name}_min"), getattr(timing, f"{name}_max")
        if not low <= nominal <= high:
            raise ProblemError(source, f"gait.timing.{name}_max" if nominal > high
                               else f"gait.timing.{name}_min",
                               f"[{low:g}, {high:g}] s must contain the nominal gait.{name} = "
                               f"{nominal:g} s (gait.timing.{name}_min <= gait.{name} <= "
                               f"gait.timing.{name}_max)")
    if timing.single_support_min > single:
        raise ProblemError(source, "gait.timing.single_support_min",
                           f"{timing.single_support_min:g} s exceeds the nominal single support "
                           f"gait.step_period - gait.takeoff - gait.landing = {single:g} s")
    if timing.takeoff_min + timing.landing_min + timing.single_support_min > \
            timing.step_period_max:
        raise ProblemError(source, "gait.timing.step_period_max",
                           f"{timing.step_period_max:g} s is shorter than the shortest step "
                           "gait.timing.takeoff_min + landing_min + single_support_min")


def step_width_min(problem: GaitProblem) -> float:
    """``gait.footsteps.step_width_min``, or its default 2 x ``foot.inner`` [m]."""
    given = problem.gait.footsteps.step_width_min
    return 2.0 * problem.foot.inner if given is None else given


def _validate_reach(problem: GaitProblem, source: str) -> None:
    """The standing pose must put each hip inside the stability circle of its leg."""
    robot, foot, gait = problem.robot, problem.foot, problem.gait
    r_min, r_max = annulus(robot)
    lateral = abs(0.5 * gait.step_width - 0.5 * robot.hip_width)
    sagittal = 0.5 * abs(gait.step_length) if gait.initial_stance is InitialStance.STAGGERED \
        else 0.0
    vertical = robot.com_height - robot.hip_offset - foot.ankle_height
    if vertical <= 0.0:
        raise ProblemError(source, "robot.com_height",
                           f"{robot.com_height:g} m puts the hips {vertical:g} m above the "
                           "ankles: they must be above them",
                           ("robot.hip_offset", "foot.ankle_height"))
    fields = ("robot.com_height", "robot.hip_offset", "robot.hip_width", "foot.ankle_height",
              "gait.step_length", "gait.step_width", "robot.thigh_length",
              "robot.shank_length", "robot.knee_flexion_min", "robot.knee_flexion_max")
    inputs = (f"from {', '.join(fields[:5])}, {fields[5]} and the knee range")
    distance = math.hypot(vertical, lateral, sagittal)
    if not r_min <= distance <= r_max:
        raise ProblemError(source, "robot.com_height",
                           f"{robot.com_height:g} m puts the hips {distance:.3f} m from the "
                           f"ankles while standing, outside the legs' reach [{r_min:.3f}, "
                           f"{r_max:.3f}] m ({inputs})", fields[1:])
    height = problem.constraints.com_height
    if height.enabled:
        # A free D may reach D_max (>= gait.D, checked above).
        amplitude = height.D_max if height.D_free else gait.D
        peak = math.hypot(vertical + 2.0 * max(amplitude, 0.0), lateral)
        if peak > r_max:
            field_name = "constraints.com_height.D_max" if height.D_free else "gait.D"
            raise ProblemError(source, field_name,
                               f"the CoM peak c_z0 + 2 D = {robot.com_height + 2 * amplitude:g} m "
                               f"puts the hips {peak:.3f} m from the stance ankle even directly "
                               f"above it, beyond the legs' reach {r_max:.3f} m",
                               (*fields[:4], *fields[5:]))
