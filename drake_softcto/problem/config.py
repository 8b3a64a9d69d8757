"""The configuration: dataclasses loaded from YAML with Drake's loader.

A config file may be partial: it is merged over the defaults
(``pydrake.common.yaml.yaml_load_typed`` with ``defaults``). Keys are
checked first against the schema, so an unknown or mistyped key is
reported with its full name (``task.pathh``) and the valid keys.
``softcto print-config`` prints the full default config.

Time discretization: any two of ``task.duration``, ``solver.horizon``
(number of intervals N) and ``solver.dt`` determine the third; an
inconsistent triple is an error naming the keys. Missing values default
to the task's duration (:data:`DEFAULT_DURATIONS`) and N = 100.
"""

# No ``from __future__ import annotations`` here: Drake's YAML loader reads
# the dataclass field types at run time.
import dataclasses
import math
import re
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed

from drake_softcto.contact.force_model import ContactParameters
from drake_softcto.contact.material import MaterialParameters
from drake_softcto.contact.normal_models import (
    HertzModel,
    HuntCrossleyModel,
    KelvinVoigtModel,
)
from drake_softcto.contact.surfaces import (
    KINDS,
    Surface,
    hertz_effective_radius,
)
from drake_softcto.robot.models import PadParameters
from drake_softcto.robot.tool import ToolParameters
from drake_softcto.validation import (
    require_finite_positive,
    require_in_range,
    require_nonnegative,
)

#: The paper's paths; ``waypoints`` reads a path from a CSV file.
BUILTIN_PATHS = ("line", "circle", "eight")
PATHS = BUILTIN_PATHS + ("waypoints",)
CONTACT_MODELS = ("hertz", "kelvin_voigt", "hunt_crossley")
INITIAL_GUESSES = ("hold", "ik")
INPUT_LIMIT_HANDLING = ("ddp", "admm")
OBJECTIVES = ("task_space", "trajectory")
FORCE_PROFILES = ("constant", "ramp", "sine")
#: The planner's model: the paper's 29 states or the welded 17.
MODEL_KINDS = ("paper", "welded")
MODEL_DERIVATIVES = ("drake_autodiff", "pinocchio", "compiled")
#: ``model.derivatives`` when unset: the fastest correct backend of each
#: model (the paper's has only Drake's).
DEFAULT_DERIVATIVES = {"welded": "compiled", "paper": "drake_autodiff"}
CONTACT_STEPS = ("implicit", "linearly_implicit")
#: Task durations [s] when neither task.duration nor two of the time keys
#: are given (peak tip speeds ~0.07-0.12 m/s at the default sizes).
DEFAULT_DURATIONS = {"line": 3.0, "circle": 4.0, "eight": 6.0}
DEFAULT_HORIZON = 100
#: Path sizes [m] when task.size is not given: the line's length, the
#: circle's radius, the figure-eight's half-width.
DEFAULT_SIZES = {"line": 0.12, "circle": 0.05, "eight": 0.06}


class ConfigError(ValueError):
    """A config value or key is invalid; the message names the key."""


@dataclass
class MaterialConfig:
    """Pad material (defaults resemble EcoFlex, see contact/material.py).

    ``contact_model`` selects the normal law: ``hertz`` (paper Eq. 1, from
    the modulus), or ``kelvin_voigt`` / ``hunt_crossley`` with the
    identified ``normal_stiffness`` K [N/m^n], ``normal_exponent`` n and
    ``normal_damping`` (D or lambda).
    """

    youngs_modulus: float = 80.0e3
    poisson_ratio: float = 0.49
    friction_coefficient: float = 0.4512
    damping: float = 13.1315
    rolling_friction: float = 0.0
    contact_model: str = "hertz"
    normal_stiffness: float = 0.0
    normal_exponent: float = 1.5
    normal_damping: float = 0.0
    #: The friction law's regularized speed ``v_eps = sqrt(|v_t|^2 +
    #: eps^2)`` [m/s] (``eps``; :mod:`drake_softcto.contact.force_model`).
    #: Measured (docs/results/friction_minima.md): 1e-2 leaves one
    #: minimum where 1e-3 has several (the circle 3 in 16 perturbed
    #: starts, the eight's default plan 7.9 % above another) and plans the
    #: circle in half the time, but predicts the station's friction worse
    #: (tangential RMSE +7 % circle, +39 % line); the default keeps 1e-3.
    friction_regularization_speed: float = 1e-3


@dataclass
class ToolConfig:
    radius: float = 0.04
    mass: float = 0.30
    tip_offset: float = 0.14
    com_offset: float = 0.061
    inertia_transverse: float = 6.3e-4
    inertia_axial: float = 1.5e-4


@dataclass
class PadConfig:
    center_x: float = 0.55
    center_y: float = 0.0
    surface_height: float = 0.10
    size_x: float = 0.30
    size_y: float = 0.30
    thickness: float = 0.06
    hydroelastic_modulus: float = 2.0e5
    hunt_crossley_dissipation: float = 5.0
    friction_coefficient: float = 0.45


@dataclass
class SurfaceConfig:
    """The surface the tool slides on (:mod:`~drake_softcto.contact.
    surfaces`): ``kind`` ``plane`` (the pad's top, normal ``+z``: the
    default), ``sphere`` or ``cylinder`` (convex, the tool outside), of
    ``radius`` [m]; ``center`` the sphere's centre or a point on the
    cylinder's axis (``null``: ``radius`` below the pad's centre at its
    height, so the surface's top is where the plane's is); ``axis`` the
    cylinder's (not vertical). Paths are drawn about the top and carried
    onto the surface (unrolled on the cylinder, projected along the
    sphere's radius); the tool's axis follows the normal. Curved
    surfaces need ``model.kind: welded``.
    """

    kind: str = "plane"
    radius: float = 0.3
    center: list[float] | None = None
    axis: list[float] = field(default_factory=lambda: [1.0, 0.0, 0.0])


#: Values of ``surface.kind``.
SURFACES = tuple(KINDS)


@dataclass
class TaskConfig:
    """The reference: a path on the pad with a desired normal force.

    ``size`` is the line's length, the circle's radius or the
    figure-eight's half-width [m]; the path is centred on the pad
    (``null``: :data:`DEFAULT_SIZES`, line 0.12 m, circle 0.05 m, eight
    0.06 m). ``duration`` ``null``: line 3 s, circle 4 s, eight 6 s
    (:data:`DEFAULT_DURATIONS`). Both are filled in when the config is
    loaded, so ``softcto print-config`` shows the values used.

    ``force_profile`` shapes the desired normal force ``F_d(t)``:
    ``constant`` (``desired_normal_force``), ``ramp`` (linear from
    ``desired_normal_force`` to ``desired_normal_force +
    force_amplitude`` over the motion) or ``sine``
    (``desired_normal_force + force_amplitude sin(2 pi t /
    force_period)``). A profile may leave ``[min_normal_force,
    max_normal_force]`` (the force bounds then bind); one that asks for a
    negative force is refused.
    """

    path: str = "circle"
    desired_normal_force: float = 5.0
    min_normal_force: float = 0.5
    max_normal_force: float = 6.0
    force_profile: str = "constant"
    force_amplitude: float = 0.0
    force_period: float = 1.0
    waypoints_file: typing.Optional[str] = None  # noqa: UP045
    duration: typing.Optional[float] = None  # noqa: UP045
    size: typing.Optional[float] = None  # noqa: UP045


@dataclass
class CostConfig:
    """Weights of the optimal control problem (see problem/costs.py).

    ``objective``: ``task_space`` (default, the paper's: tip path, force
    profile, tool orientation, effort, a weak posture regularization
    toward one nominal posture) or ``trajectory`` (every term tracks the
    per-knot IK trajectory and its inverse-dynamics inputs, a rollout of
    the model: the optimum is known in advance; kept for comparison).
    """

    objective: str = "task_space"
    normal_force: float = 20.0
    tangential_force: float = 2.0
    tip_position: float = 2.0e4
    tip_velocity: float = 20.0
    tool_orientation: float = 50.0
    tool_angular_velocity: float = 0.5
    pose_tracking: float = 200.0
    pose_tracking_smoothing: float = 1e-3
    orientation_tracking: float = 20.0
    joint_posture: float = 0.1
    joint_velocity: float = 1e-2
    #: The arm's self-motion rate (the joint rates along the null space
    #: of the tool's Jacobian at each knot's reference posture; welded
    #: model): the one motion the task's terms do not see
    #: (``problem/costs.py``, :class:`WeldedTrackingCost`).
    self_motion_velocity: float = 1.0
    wrench_force: float = 1e-3
    wrench_torque: float = 1e-1
    joint_torque: float = 1e-5
    terminal_factor: float = 10.0


@dataclass
class ConstraintConfig:
    """Bounds of the projection block. Joint limits come from the model
    (the iiwa14 URDF): positions less ``joint_limit_margin`` [rad], rates
    and efforts times ``velocity_limit_fraction`` and
    ``effort_limit_fraction`` (in (0, 1]: a safety margin on a real
    robot)."""

    wrench_force_limit: float = 30.0
    wrench_torque_limit: float = 3.0
    joint_limit_margin: float = 0.02
    enforce_velocity_limits: bool = True
    velocity_limit_fraction: float = 1.0
    effort_limit_fraction: float = 1.0


@dataclass
class SolverConfig:
    """Planner settings. DDP-ADMM: solvers/admm.py documents each stopping
    rule; ``time_limit`` caps every solver; ``nlp_max_iterations`` is
    IPOPT's/SNOPT's (major) iteration limit. ``input_limits``: ``admm``
    (default) projects the wrench and effort boxes in the ADMM's
    projection block, as the paper does; ``ddp`` enforces them inside the
    DDP block (control-limited DDP, exact at the limit). Measured on the
    paper's model (circle, N = 50, wrench force limit 3.5 N): ``admm``
    converges (144 iterations); ``ddp`` diverges, because a saturated
    wrench has no feedback left for the free tool's unstable tilt (the
    clamped rows of ``K`` are zero), so it is an option for models
    without that mode."""

    horizon: typing.Optional[int] = None  # noqa: UP045
    dt: typing.Optional[float] = None  # noqa: UP045
    max_iterations: int = 200
    ddp_iterations: int = 5
    ddp_tolerance: float = 1e-6
    absolute_tolerance: float = 1e-4
    relative_tolerance: float = 1e-5
    coupling_tolerance: float = 1e-3
    #: Largest constraint violation (natural units) of a ``converged``
    #: ADMM plan, besides its residual tests; none by default.
    violation_tolerance: typing.Optional[float] = None  # noqa: UP045
    #: The KKT judge (:mod:`drake_softcto.solvers.kkt`): a plan is
    #: ``converged`` only when its Newton decrement of the Lagrangian
    #: (relative to max(|J|, 1)), its largest violation (in each row's
    #: unit) and its complementarity (relative) are within these.
    kkt_stationarity_tolerance: float = 1e-6
    kkt_feasibility_tolerance: float = 1e-4
    kkt_complementarity_tolerance: float = 1e-6
    rho: float = 0.1
    coupling_penalty: float = 0.01
    residual_balancing: bool = True
    balancing_ratio: float = 2.0
    balancing_hold: int = 5
    time_limit: float = 600.0
    workers: int = 2
    second_order: bool = False
    polish: bool = True
    polish_iterations: int = 30
    nlp_max_iterations: int = 3000
    initial_guess: str = "hold"
    input_limits: str = "admm"


@dataclass
class ControllerConfig:
    """Cartesian wrench controller of the validation station (issue 6)."""

    translational_stiffness: float = 1000.0
    # About half of critical damping of the closed-loop normal mode (the
    # arm's ~20 kg effective mass at the tool on the pad's ~3 kN/m plus
    # the controller's spring): 60 Ns/m left it ringing at ~1.7 Hz.
    translational_damping: float = 200.0
    rotational_stiffness: float = 40.0
    rotational_damping: float = 2.0
    nullspace_stiffness: float = 20.0
    nullspace_damping: float = 5.0
    rate: float = 1000.0
    inertia_feedforward: bool = True
    settle_time: float = 0.5
    stiffness_sweep: typing.List[float] = field(  # noqa: UP006
        default_factory=lambda: [250.0, 500.0, 1000.0, 2000.0])


@dataclass
class ModelConfig:
    """The planner's dynamics model. ``kind``: ``welded`` (default; 17
    states: the tool welded to the arm, contact force; inputs the joint
    torques; the wrench is recovered from the plan; see
    ``drake_softcto.welded.problem``) or ``paper`` (the paper's 29
    states: arm, free tool held by a coupling constraint, contact force;
    inputs the flange wrench and the joint torques; kept to reproduce the
    paper). The welded model is the default by measurement: it solves
    what the paper's model cannot (the 8 cm circle at N = 50, 10 N at N =
    50, which the paper's dt bound refuses; its optimal inputs replayed
    open loop stay in the model's domain, where the free tool's tilt mode
    diverges from round-off) in a fraction of the time.
    ``derivatives``: the welded model's backend, ``compiled`` (the
    default for the welded model: Pinocchio's C++ with the per-knot
    arithmetic compiled by numba, :mod:`~drake_softcto.welded.
    compiled`), ``pinocchio`` (Pinocchio's analytic derivatives
    of the same URDF with the contact and chain rule in numpy) or
    ``drake_autodiff`` (the reference; the paper's model always uses
    it); all three are tested equal to round-off; left unset, the
    model's default is filled in. ``contact_step``: the
    paper model's tool-contact step, ``implicit`` (the step equation
    solved by Newton with a robust fallback) or ``linearly_implicit``
    (one Newton step, one 3x3 solve; the welded model always uses it).
    Measured on the paper's model at the default dt (0.03-0.06 s): the
    linearly implicit step makes the tool block 10x cheaper (52 against
    522 us per knot) but no task converges with it (circle and line
    stop at 200 iterations with path errors of 54 and 75 mm, the eight
    diverges): the free tool's light, stiffly coupled contact needs the
    solved step there, so it stays the default."""

    kind: str = "welded"
    derivatives: typing.Optional[str] = None  # noqa: UP045
    contact_step: str = "implicit"


@dataclass
class MpcConfig:
    """Receding-horizon control in the station (``softcto mpc``,
    ``drake_softcto.control.mpc``): a re-plan every ``period`` seconds
    over ``horizon`` knots of ``solver.dt``, at most ``iterations`` ADMM
    iterations of ``ddp_iterations`` DDP iterations each, warm-started
    from the previous solution shifted by the elapsed time. One iteration
    by measurement (circle and eight, pad 30 % softer and 1.5 mm higher:
    normal-force RMSE 0.096 / 0.162 N against 0.126 / 0.148 N with two,
    at 18 / 19 ms median update time against 28 / 34 ms)."""

    period: float = 0.02
    horizon: int = 25
    iterations: int = 1
    ddp_iterations: int = 1
    #: Carry the ADMM splitting (duals, projections, penalties) from
    #: update to update (``False``: zero duals at every update).
    carry_duals: bool = True
    #: Plan each update from the state predicted at the time its plan
    #: is applied (``period`` later: the measurement rolled forward
    #: through the plan in force) instead of the measured one. Off by
    #: measurement (idle, 50 Hz): the mismatch circle 0.096 N RMSE
    #: either way (path 1.08 against 0.94 mm), the max-force case peak
    #: 5.79 against 5.81 N but feasible RMSE 0.170 against 0.129 N.
    compensate_delay: bool = False
    #: Online estimation of the pad (:mod:`drake_softcto.control.
    #: estimation`) fed to the planner at every update: ``off``,
    #: ``stiffness`` (the normal law's stiffness, the surface where the
    #: config says) or ``stiffness_height`` (both).
    estimate: str = "off"
    #: Memory of the estimator [s]: old samples weigh ``exp(-age / T)``.
    estimate_time_constant: float = 1.0
    #: Standard deviation of the measured normal force [N].
    estimate_force_noise: float = 0.05
    #: Prior standard deviations: the stiffness as a ratio, the surface
    #: height [m] (what the estimate returns to without excitation).
    estimate_prior_stiffness: float = 0.3
    estimate_prior_height: float = 0.003
    #: Samples below this normal force [N] are not used (no contact).
    estimate_min_force: float = 0.5
    #: A probe for the estimator: the MPC plans toward the force profile
    #: plus ``probe_amplitude sin(2 pi t / probe_period)`` [N] for the
    #: task's first ``probe_duration`` seconds (whole periods; the
    #: metrics stay against the task's own profile). A constant force
    #: shows the estimator one point of the normal law, where stiffness
    #: and height trade off; the probe shows it the slope. 0: none.
    probe_amplitude: float = 0.0
    probe_period: float = 0.5
    probe_duration: float = 1.0
    #: Constraint tightening [N]: the plans keep the normal force this far
    #: inside ``[task.min_normal_force, task.max_normal_force]`` (the
    #: closed loop overshoots a plan that touches a bound; measured in
    #: ``mpc.json`` against the true bounds); with ``limit_reference``
    #: the profile they track is limited to the tightened window too (a
    #: target on the bound, beyond the tightened row, pulled 2 % of the
    #: maximum-force case's plans over the cap; 0-0.5 % with it).
    force_margin: float = 0.0
    #: Extra ADMM iterations (each of ``ddp_iterations`` DDP iterations,
    #: the splitting continued) an update may take while its plan is
    #: outside a set beyond the KKT judge's feasibility tolerance at a
    #: knot after the first (world terms: with the force offset), and
    #: while the update's compute time, with one more iteration as long
    #: as the last, stays within ``feasibility_budget`` x ``period`` (0:
    #: the budget of ``iterations`` alone).
    feasibility_iterations: int = 0
    feasibility_budget: float = 0.8
    #: Integral action on the normal force (:meth:`~drake_softcto.
    #: control.mpc.MpcController._update_offset`): every update during
    #: the task, in contact, ``d += (T / tau) e`` (``T`` the period, ``tau
    #: = force_offset_time_constant`` [s]), and the plans aim ``d`` below
    #: the reference and keep ``d`` inside the force bounds: a steady
    #: error of the loop is removed. ``force_offset_error``: ``e = F_n -
    #: F_ref`` against the limited reference (``reference``), or against
    #: what the plan in force predicts for now, ``F_n - (N.F_plan + d_plan)``
    #: (``plan``, the disturbance observer of offset-free MPC: the loop's
    #: lag behind a rising reference does not wind it up).
    force_offset: bool = False
    force_offset_time_constant: float = 0.1
    force_offset_error: str = "reference"
    #: Each update's initial guess: the last plan shifted to the new knot
    #: times and rolled out from the measurement, its inputs as they were
    #: (``open_loop``) or with the last plan's DDP gains on the state's
    #: departure from it (``closed_loop``, during the task; the settling
    #: keeps ``open_loop``). Measurements in :mod:`drake_softcto.control.
    #: mpc`.
    warm_start: str = "closed_loop"
    #: Plan toward the force profile limited to ``[task.min_normal_force,
    #: task.max_normal_force]`` (the force term's constrained optimum knot
    #: by knot; the profile ``feasible_normal_force_rmse_N`` is measured
    #: against) instead of the task's profile.
    limit_reference: bool = True


#: Values of ``mpc.estimate``.
ESTIMATES = ("off", "stiffness", "stiffness_height")
#: Values of ``mpc.warm_start``.
WARM_STARTS = ("open_loop", "closed_loop")
#: Values of ``mpc.force_offset_error``.
FORCE_OFFSET_ERRORS = ("reference", "plan")


@dataclass
class Config:
    model: ModelConfig = field(default_factory=ModelConfig)
    material: MaterialConfig = field(default_factory=MaterialConfig)
    tool: ToolConfig = field(default_factory=ToolConfig)
    pad: PadConfig = field(default_factory=PadConfig)
    surface: SurfaceConfig = field(default_factory=SurfaceConfig)
    task: TaskConfig = field(default_factory=TaskConfig)
    cost: CostConfig = field(default_factory=CostConfig)
    constraints: ConstraintConfig = field(default_factory=ConstraintConfig)
    solver: SolverConfig = field(default_factory=SolverConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    mpc: MpcConfig = field(default_factory=MpcConfig)


# -- loading ----------------------------------------------------------------

def _field_types(cls) -> dict:
    hints = typing.get_type_hints(cls)
    return {f.name: hints[f.name] for f in dataclasses.fields(cls)}


_FLOAT_LITERAL = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?")


def _accepts(annotation, value) -> bool:
    origin = typing.get_origin(annotation)
    if origin in (typing.Union, types.UnionType):
        return any(_accepts(a, value) for a in typing.get_args(annotation))
    if annotation is type(None):
        return value is None
    if annotation is bool:
        return isinstance(value, bool)
    if annotation is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if annotation is float:
        if isinstance(value, str):  # YAML 1.1 reads 1e-4 as a string
            return _FLOAT_LITERAL.fullmatch(value.strip()) is not None
        return isinstance(value, (int, float)) and not isinstance(value,
                                                                  bool)
    if annotation is str:
        return isinstance(value, str)
    if origin is list:
        (item,) = typing.get_args(annotation)
        return (isinstance(value, list) and len(value) > 0
                and all(_accepts(item, v) for v in value))
    return True


_TYPE_NAMES = {float: "a number", int: "an integer", str: "a string",
               bool: "true or false"}


def _type_name(annotation) -> str:
    if typing.get_origin(annotation) is list:
        (item,) = typing.get_args(annotation)
        plural = {float: "numbers", int: "integers", str: "strings"}
        return f"a non-empty list of {plural.get(item, str(item))}"
    args = [a for a in typing.get_args(annotation) if a is not type(None)]
    if args:
        return " or ".join(_TYPE_NAMES.get(a, str(a)) for a in args) + (
            " (or null)")
    return _TYPE_NAMES.get(annotation, str(annotation))


def _join(prefix: str, key: str) -> str:
    return f"{prefix}.{key}" if prefix else key


#: Choice keys with an ``off`` value, which YAML 1.1 reads as False.
_OFF_KEYS = (("mpc", "estimate"),)


def _read_off(data) -> bool:
    """Replace the False of an unquoted ``off`` by "off" in the keys of
    :data:`_OFF_KEYS` (in place); True when one was replaced."""
    changed = False
    for section, key in _OFF_KEYS:
        part = data.get(section) if isinstance(data, dict) else None
        if isinstance(part, dict) and part.get(key) is False:
            part[key] = "off"
            changed = True
    return changed


def _check_keys(cls, data, prefix: str) -> None:
    if not isinstance(data, dict):
        raise ConfigError(f"'{prefix or 'config'}' must be a mapping of "
                          f"keys (got {type(data).__name__})")
    fields = _field_types(cls)
    for key, value in data.items():
        name = _join(prefix, str(key))
        if key not in fields:
            raise ConfigError(
                f"unknown config key '{name}' (valid keys: "
                f"{', '.join(_join(prefix, k) for k in fields)})")
        annotation = fields[key]
        if dataclasses.is_dataclass(annotation):
            _check_keys(annotation, value, name)
        elif not _accepts(annotation, value):
            raise ConfigError(f"config key '{name}' must be "
                              f"{_type_name(annotation)} (got {value!r})")


def load_config(path: str | Path | None = None,
                text: str | None = None,
                base_dir: str | Path | None = None,
                defaults: Config | None = None) -> Config:
    """The default config (or ``defaults``), with a YAML file (or text)
    merged over it.

    Relative file names in the config (``task.waypoints_file``) are taken
    from the config file's folder (``base_dir`` for text; the working
    directory when neither is known).
    """
    if path is not None:
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"config file not found: {path}")
        text = path.read_text()
        base_dir = path.parent if base_dir is None else base_dir
    config = defaults if defaults is not None else Config()
    if text:
        try:
            data = yaml.safe_load(text)
        except yaml.YAMLError as error:
            where = str(path) if path is not None else "the config text"
            detail = " ".join(str(error).replace(
                '"<unicode string>"', where).split())
            raise ConfigError(f"{where} is not valid YAML: {detail}"
                              ) from None
        if data is not None:
            if _read_off(data):
                text = yaml.safe_dump(data)
            _check_keys(Config, data, "")
            config = yaml_load_typed(schema=Config, data=text,
                                     defaults=config)
    name = config.task.waypoints_file
    if name and base_dir is not None and not Path(name).is_absolute():
        config = dataclasses.replace(config, task=dataclasses.replace(
            config.task, waypoints_file=str(Path(base_dir) / name)))
    return resolve(config)


def config_to_yaml(config: Config) -> str:
    return yaml_dump_typed(config)


def config_to_dict(config: Config) -> dict:
    return dataclasses.asdict(config)


# -- validation and the time grid -------------------------------------------

def resolve(config: Config) -> Config:
    """Validate every value and fill in the duration/horizon/dt triple."""
    m, k, s = config.material, config.task, config.solver
    _check(lambda: material_parameters(config))
    _check(lambda: tool_parameters(config))
    _check_surface(config)
    _check(lambda: pad_parameters(config))
    if m.contact_model in CONTACT_MODELS:
        _check(lambda: contact_parameters(config))
    if k.path not in PATHS:
        raise ConfigError(f"task.path must be one of {', '.join(PATHS)} "
                          f"(got {k.path!r})")
    if m.contact_model not in CONTACT_MODELS:
        raise ConfigError("material.contact_model must be one of "
                          f"{', '.join(CONTACT_MODELS)} "
                          f"(got {m.contact_model!r})")
    _check(lambda: require_finite_positive("task.desired_normal_force",
                                           k.desired_normal_force))
    _check(lambda: require_finite_positive("task.min_normal_force",
                                           k.min_normal_force))
    if not k.min_normal_force < k.max_normal_force:
        raise ConfigError(
            "need task.min_normal_force < task.max_normal_force (got "
            f"{k.min_normal_force:g}, {k.max_normal_force:g})")
    _check_force_profile(k)
    if config.cost.objective not in OBJECTIVES:
        raise ConfigError("cost.objective must be one of "
                          f"{', '.join(OBJECTIVES)} "
                          f"(got {config.cost.objective!r})")
    if k.size is not None:
        _check(lambda: require_in_range("task.size", k.size, 0.005, 0.12,
                                        low_inclusive=True))
    default_duration = DEFAULT_DURATIONS.get(k.path)
    if k.path == "waypoints":
        default_duration = _check_waypoints(config)
    if config.model.derivatives is None and config.model.kind in (
            MODEL_KINDS):
        config = dataclasses.replace(config, model=dataclasses.replace(
            config.model, derivatives=DEFAULT_DERIVATIVES[
                config.model.kind]))
    for key, value, valid in (
            ("model.kind", config.model.kind, MODEL_KINDS),
            ("model.derivatives", config.model.derivatives,
             MODEL_DERIVATIVES),
            ("model.contact_step", config.model.contact_step,
             CONTACT_STEPS)):
        if value not in valid:
            raise ConfigError(f"{key} must be one of {', '.join(valid)} "
                              f"(got {value!r})")
    _check(lambda: require_in_range("mpc.period", config.mpc.period, 1e-3,
                                    1.0, low_inclusive=True))
    if not config.mpc.feasibility_iterations >= 0:
        raise ConfigError(f"mpc.feasibility_iterations must be >= 0 (got "
                          f"{config.mpc.feasibility_iterations})")
    _check(lambda: require_in_range(
        "mpc.feasibility_budget", config.mpc.feasibility_budget, 0.0, 1.0))
    for name in ("horizon", "iterations", "ddp_iterations"):
        value = getattr(config.mpc, name)
        if value < (2 if name == "horizon" else 1):
            raise ConfigError(f"mpc.{name} must be >= "
                              f"{2 if name == 'horizon' else 1} (got "
                              f"{value})")
    if config.mpc.force_offset_error not in FORCE_OFFSET_ERRORS:
        raise ConfigError(f"mpc.force_offset_error must be one of "
                          f"{', '.join(FORCE_OFFSET_ERRORS)} (got "
                          f"{config.mpc.force_offset_error!r})")
    if config.mpc.warm_start not in WARM_STARTS:
        raise ConfigError(f"mpc.warm_start must be one of "
                          f"{', '.join(WARM_STARTS)} (got "
                          f"{config.mpc.warm_start!r})")
    if config.mpc.estimate not in ESTIMATES:
        raise ConfigError(f"mpc.estimate must be one of "
                          f"{', '.join(ESTIMATES)} (got "
                          f"{config.mpc.estimate!r})")
    if not config.mpc.force_margin >= 0.0 or not (
            2.0 * config.mpc.force_margin
            < k.max_normal_force - k.min_normal_force):
        raise ConfigError(
            f"mpc.force_margin must be >= 0 and leave a force window "
            f"(valid [0, {0.5 * (k.max_normal_force - k.min_normal_force):g})"
            f" N; got {config.mpc.force_margin!r})")
    for name in ("estimate_time_constant", "estimate_force_noise",
                 "force_offset_time_constant",
                 "estimate_prior_stiffness", "estimate_prior_height",
                 "estimate_min_force", "probe_period", "probe_duration"):
        _check(lambda name=name: require_finite_positive(
            f"mpc.{name}", getattr(config.mpc, name)))
    _check_probe(config.mpc, k)
    if (config.model.derivatives != "drake_autodiff"
            and config.model.kind != "welded"):
        raise ConfigError(f"model.derivatives: "
                          f"{config.model.derivatives} needs model.kind: "
                          "welded (the paper's model uses Drake AutoDiffXd)")
    if config.model.kind == "welded" and (
            config.cost.objective != "task_space"):
        raise ConfigError("model.kind: welded supports cost.objective: "
                          f"task_space only (got {config.cost.objective!r})")
    if s.input_limits not in INPUT_LIMIT_HANDLING:
        raise ConfigError("solver.input_limits must be one of "
                          f"{', '.join(INPUT_LIMIT_HANDLING)} "
                          f"(got {s.input_limits!r})")
    if s.initial_guess not in INITIAL_GUESSES:
        raise ConfigError("solver.initial_guess must be one of "
                          f"{', '.join(INITIAL_GUESSES)} "
                          f"(got {s.initial_guess!r})")
    if s.balancing_hold < 0:
        raise ConfigError("solver.balancing_hold must be >= 0 (got "
                          f"{s.balancing_hold})")
    for name in ("max_iterations", "ddp_iterations", "workers",
                 "nlp_max_iterations", "polish_iterations"):
        value = getattr(s, name)
        if value < 1:
            raise ConfigError(f"solver.{name} must be >= 1 (got {value})")
    for name in ("ddp_tolerance", "absolute_tolerance", "relative_tolerance",
                 "coupling_tolerance", "rho", "coupling_penalty",
                 "time_limit", "balancing_ratio"):
        _check(lambda n=name: require_finite_positive(
            f"solver.{n}", getattr(s, n)))
    if s.violation_tolerance is not None:
        _check(lambda: require_finite_positive(
            "solver.violation_tolerance", s.violation_tolerance))
    for f in dataclasses.fields(CostConfig):
        if f.name == "objective":
            continue
        _check(lambda n=f.name: require_nonnegative(
            f"cost.{n}", getattr(config.cost, n)))
    _check(lambda: require_finite_positive(
        "cost.pose_tracking_smoothing", config.cost.pose_tracking_smoothing))
    _check(lambda: check_controller(config.controller))
    c = config.constraints
    _check(lambda: require_finite_positive("constraints.wrench_force_limit",
                                           c.wrench_force_limit))
    _check(lambda: require_finite_positive(
        "constraints.wrench_torque_limit", c.wrench_torque_limit))
    _check(lambda: require_nonnegative("constraints.joint_limit_margin",
                                       c.joint_limit_margin))
    for name in ("velocity_limit_fraction", "effort_limit_fraction"):
        _check(lambda n=name: require_in_range(
            f"constraints.{n}", getattr(c, n), 0.0, 1.0,
            low_inclusive=False))
    duration, horizon, dt = _time_grid(k.duration, s.horizon, s.dt,
                                       default_duration)
    size = DEFAULT_SIZES.get(k.path) if k.size is None else k.size
    if config.surface.kind != "plane" and size is not None:
        _check_tilt(config, size)
    return dataclasses.replace(
        config, task=dataclasses.replace(k, duration=duration, size=size),
        solver=dataclasses.replace(s, horizon=horizon, dt=dt))


def _check_surface(config: Config) -> None:
    """``surface.*`` (one line naming the key and the valid range)."""
    f = config.surface
    if f.kind not in SURFACES:
        raise ConfigError(f"surface.kind must be one of "
                          f"{', '.join(SURFACES)} (got {f.kind!r})")
    if f.kind == "plane":
        return
    _check(lambda: require_in_range("surface.radius", f.radius, 0.02, 10.0,
                                    low_inclusive=True))
    for key, value in (("center", f.center), ("axis", f.axis)):
        if value is not None and len(value) != 3:
            raise ConfigError(f"surface.{key} must be a list of 3 numbers "
                              f"(x, y, z) [m] (got {value})")
    if config.model.kind != "welded":
        raise ConfigError(f"surface.kind: {f.kind} needs model.kind: welded "
                          f"(got {config.model.kind!r})")
    _check(lambda: surface_of(config))


#: The largest tilt of a curved surface's normal from vertical a path may
#: reach [deg] (the tool's axis follows the normal).
MAX_TILT_DEG = 60.0


def _check_tilt(config: Config, size: float) -> None:
    """The path's farthest point from the top (the line's half length,
    the circle's radius, the eight's half-width) tilts the normal by at
    most :data:`MAX_TILT_DEG` (sphere: ``atan(r / R)`` under the central
    projection; cylinder: ``r / R`` across the axis, unrolled)."""
    f = config.surface
    reach = size / 2 if config.task.path == "line" else size
    tilt = math.degrees(math.atan(reach / f.radius) if f.kind == "sphere"
                        else reach / f.radius)
    if tilt > MAX_TILT_DEG:
        raise ConfigError(
            f"task.size = {size:g} m tilts the {f.kind}'s normal by "
            f"{tilt:.0f} deg from vertical (valid <= {MAX_TILT_DEG:.0f}: a "
            f"task.size <= {_largest_size(config):.3g} m or a larger "
            "surface.radius)")


def _largest_size(config: Config) -> float:
    f = config.surface
    theta = math.radians(MAX_TILT_DEG)
    reach = (f.radius * math.tan(theta) if f.kind == "sphere"
             else f.radius * theta)
    return 2 * reach if config.task.path == "line" else reach


def hertz_radius(config: Config) -> float:
    """The Hertz law's radius: the tool's on the plane, the relative one
    on a curved surface (:func:`~drake_softcto.contact.surfaces.
    hertz_effective_radius`; identification fits with it too)."""
    if config.surface.kind == "plane":
        return config.tool.radius
    return float(hertz_effective_radius(config.tool.radius,
                                        surface_of(config)))


def surface_of(config: Config) -> Surface:
    """The :class:`~drake_softcto.contact.surfaces.Surface` of
    ``config.surface`` (its default centre: the top at the pad's)."""
    f, pad = config.surface, config.pad
    top = (pad.center_x, pad.center_y, pad.surface_height)
    if f.kind == "plane":
        return Surface("plane", math.inf, top)
    axis = tuple(float(a) for a in f.axis)
    if f.center is not None:
        center = tuple(float(c) for c in f.center)
    else:
        up = Surface(f.kind, f.radius, top, axis).up
        center = tuple(float(c) for c in np.asarray(top)
                       - float(f.radius) * up)
    return Surface(f.kind, float(f.radius), center, axis)


def _check_waypoints(config: Config) -> float:
    """The waypoints file of ``task.path: waypoints`` read and checked
    (rows named); returns the path's default duration [s]."""
    from drake_softcto.problem.waypoints import (
        DEFAULT_SPEED,
        check_on_pad,
        read_waypoints,
    )

    name = config.task.waypoints_file
    if not name:
        raise ConfigError("task.path: waypoints needs task.waypoints_file "
                          "(a CSV with columns x,y [m])")
    try:
        waypoints = read_waypoints(name)
        p = config.pad
        check_on_pad(waypoints, (p.size_x / 2, p.size_y / 2),
                     config.tool.radius)
    except ValueError as error:
        raise ConfigError(f"task.waypoints_file: {error}") from error
    return max(2.0, waypoints.length / DEFAULT_SPEED)


def _check_probe(m: MpcConfig, task: TaskConfig) -> None:
    """``mpc.probe_*``: a nonnegative amplitude, at least one whole
    period in the duration, no negative force asked for."""
    a = m.probe_amplitude
    if not (math.isfinite(a) and a >= 0.0):
        raise ConfigError(f"mpc.probe_amplitude must be a finite number "
                          f">= 0 [N] (got {a!r})")
    if a > 0.0 and m.probe_duration < m.probe_period:
        raise ConfigError(
            f"mpc.probe_duration must hold at least one probe_period "
            f"(valid >= {m.probe_period:g} s; got {m.probe_duration!r})")
    if a >= task.desired_normal_force:
        raise ConfigError(
            f"mpc.probe_amplitude must be below task.desired_normal_force "
            f"(valid [0, {task.desired_normal_force:g}) N; got {a!r})")


def _check_force_profile(task: TaskConfig) -> None:
    """The profile's keys, and a positive force throughout."""
    if task.force_profile not in FORCE_PROFILES:
        raise ConfigError("task.force_profile must be one of "
                          f"{', '.join(FORCE_PROFILES)} "
                          f"(got {task.force_profile!r})")
    if not math.isfinite(task.force_amplitude):
        raise ConfigError("task.force_amplitude must be a finite number "
                          f"(got {task.force_amplitude})")
    _check(lambda: require_finite_positive("task.force_period",
                                           task.force_period))
    lowest = task.desired_normal_force
    if task.force_profile == "ramp":
        lowest += min(task.force_amplitude, 0.0)
    elif task.force_profile == "sine":
        lowest -= abs(task.force_amplitude)
    if task.force_profile != "constant" and not lowest > 0.0:
        raise ConfigError(
            f"task.force_amplitude = {task.force_amplitude:g} N makes the "
            f"{task.force_profile} profile reach {lowest:g} N: the desired "
            "normal force must stay > 0 (the pad cannot pull); need "
            f"|task.force_amplitude| < {task.desired_normal_force:g} N")


def check_controller(controller: ControllerConfig) -> None:
    """Every ``controller.*`` value >= 0 and the rate > 0 (``ValueError``
    naming the key); also checked by the controller it configures."""
    for f in dataclasses.fields(ControllerConfig):
        require_nonnegative(f"controller.{f.name}",
                            getattr(controller, f.name))
    require_finite_positive("controller.rate", controller.rate)


def _check(call) -> None:
    try:
        call()
    except ValueError as error:
        raise ConfigError(str(error)) from error


def _time_grid(duration, horizon, dt, default_duration):
    for name, value in (("task.duration", duration), ("solver.dt", dt)):
        if value is not None and not (value > 0 and math.isfinite(value)):
            raise ConfigError(f"{name} must be > 0 (got {value})")
    if horizon is not None and horizon < 1:
        raise ConfigError(f"solver.horizon must be >= 1 (got {horizon})")
    given = sum(v is not None for v in (duration, horizon, dt))
    if given == 3:
        if abs(duration - horizon * dt) > 1e-9 * max(1.0, duration):
            raise ConfigError(
                f"inconsistent time grid: task.duration = {duration:g} s but "
                f"solver.horizon x solver.dt = {horizon} x {dt:g} = "
                f"{horizon * dt:g} s (give any two of the three)")
        return duration, horizon, dt
    if duration is None and not (horizon is not None and dt is not None):
        duration = default_duration
    if duration is not None and horizon is not None:
        return duration, horizon, duration / horizon
    if horizon is not None and dt is not None:
        return horizon * dt, horizon, dt
    if dt is not None:  # with the duration: the horizon must be integral
        n = duration / dt
        if abs(n - round(n)) > 1e-9 * max(1.0, n):
            raise ConfigError(
                f"task.duration / solver.dt = {duration:g} / {dt:g} = "
                f"{n:g} is not an integer number of intervals "
                "(solver.horizon)")
        return duration, int(round(n)), dt
    return duration, DEFAULT_HORIZON, duration / DEFAULT_HORIZON


# -- conversion to the library's parameter objects --------------------------

def material_parameters(config: Config) -> MaterialParameters:
    m = config.material
    return MaterialParameters(m.youngs_modulus, m.poisson_ratio,
                              m.friction_coefficient, m.damping,
                              m.rolling_friction)


def tool_parameters(config: Config) -> ToolParameters:
    return ToolParameters(**dataclasses.asdict(config.tool))


def pad_parameters(config: Config) -> PadParameters:
    p = config.pad
    return PadParameters((p.center_x, p.center_y), p.surface_height,
                         (p.size_x, p.size_y), p.thickness,
                         p.hydroelastic_modulus, p.hunt_crossley_dissipation,
                         p.friction_coefficient,
                         None if config.surface.kind == "plane"
                         else surface_of(config))


def contact_parameters(config: Config) -> ContactParameters:
    """The contact model the planner uses (``material.contact_model``)."""
    m, t = config.material, config.tool
    material = material_parameters(config)
    if m.contact_model == "hertz":
        law = HertzModel(material.reduced_modulus, hertz_radius(config))
    else:
        _check(lambda: require_finite_positive("material.normal_stiffness",
                                               m.normal_stiffness))
        _check(lambda: require_nonnegative("material.normal_damping",
                                           m.normal_damping))
        if m.contact_model == "kelvin_voigt":
            law = KelvinVoigtModel(m.normal_stiffness, m.normal_damping)
        else:
            _check(lambda: require_in_range("material.normal_exponent",
                                            m.normal_exponent, 1.0, 3.0))
            law = HuntCrossleyModel(m.normal_stiffness, m.normal_exponent,
                                    m.normal_damping)
    _check(lambda: require_in_range(
        "material.friction_regularization_speed",
        m.friction_regularization_speed, 1e-5, 0.1, low_inclusive=True))
    return ContactParameters(law, m.friction_coefficient, m.damping,
                             m.poisson_ratio, t.radius, t.mass,
                             m.friction_regularization_speed)
