"""The solver benchmark's cases: the paper's tasks and the binding
constraint variants (``softcto benchmark --only solvers --suite``).

``tasks``: the line, circle and figure-eight at the default config.
``constrained``: plans in which one constraint set must bind, from the
planning issue (circle r = 25 mm; the optimizer has to find where):
a wrench limit below the friction the circle needs, a normal-force cap
under a sine force profile, a joint-limit margin that cuts the path's
postures, and a duration short enough for the centripetal friction set.
:data:`BINDING_CASES` holds these and three more (the test suite's).
Every case is a config text at a given horizon ``N`` (the duration is
the case's, ``dt = T / N``).
"""

from __future__ import annotations

#: name -> (task keys, extra config, the violation key it binds).
BINDING_CASES = {
    # ~4 N of friction and inertia needed; 3.5 N allowed.
    "wrench_force": (", duration: 2.0",
                     "constraints: {wrench_force_limit: 3.5}\n",
                     "input_limits"),
    # F_d(t) = 5 + sin(2 pi t): peaks at 6 N, capped at 5.5 N.
    "max_normal_force": (", duration: 2.0, force_profile: sine, "
                         "force_amplitude: 1.0, force_period: 1.0, "
                         "max_normal_force: 5.5", "", "max_normal_force"),
    # F_d(t) ramps from 5 N to 1 N, floored at 2 N.
    "min_normal_force": (", duration: 2.0, force_profile: ramp, "
                         "force_amplitude: -4.0, min_normal_force: 2.0", "",
                         "min_normal_force"),
    # Joint 4 comes within 0.34 rad of its lower limit on the IK path
    # (0.42 rad at the start); 0.40 rad is kept.
    "joint_positions": (", duration: 2.0",
                        "constraints: {joint_limit_margin: 0.4}\n",
                        "joint_limits"),
    # Joint 4 needs 0.47 rad/s; 30 % of its 1.31 rad/s limit is 0.39.
    "joint_velocities": (", duration: 2.0",
                         "constraints: {velocity_limit_fraction: 0.3}\n",
                         "joint_limits"),
    # Joint 2 needs 16.5 % of its 320 N m to hold, 18.6 % on the IK path;
    # 17.5 % allowed.
    "effort": (", duration: 2.0",
               "constraints: {effort_limit_fraction: 0.175}\n",
               "input_limits"),
    # The circle in 0.6 s: 0.49 m/s at its peak, where m |kappa| v^2 <=
    # mu F_z allows 0.43 m/s.
    "centripetal_friction": (", duration: 0.6", "",
                             "centripetal_friction"),
}

#: Cases that bind several sets at once: name -> (task keys, extra
#: config, the sets that bind).
COMBINED_CASES = {
    # The sine capped at 5.5 N under the 3.5 N wrench limit.
    "wrench_and_max_normal_force": (
        ", duration: 2.0, force_profile: sine, force_amplitude: 1.0, "
        "force_period: 1.0, max_normal_force: 5.5",
        "constraints: {wrench_force_limit: 3.5}\n",
        ("wrench_force", "max_normal_force")),
}

#: The other profiles of the force sets and the torque limit (the
#: certified-convergence issue's list): name -> (task keys, extra config,
#: the sets that bind). The start state is at F_d(0), so a constant
#: profile's bound sits at its target: it binds where the free plan
#: leaves it (the free circle's force stays within ~2 mN of 5 N).
PROFILE_CASES = {
    # Constant 5 N, capped at 5 N.
    "max_normal_force_constant": (
        ", duration: 2.0, max_normal_force: 5.0", "",
        ("max_normal_force",)),
    # F_d(t) ramps from 5 N to 7 N, capped at 6 N.
    "max_normal_force_ramp": (
        ", duration: 2.0, force_profile: ramp, force_amplitude: 2.0, "
        "max_normal_force: 6.0", "", ("max_normal_force",)),
    # Constant 5 N, floored at 5 N.
    "min_normal_force_constant": (
        ", duration: 2.0, min_normal_force: 5.0", "",
        ("min_normal_force",)),
    # F_d(t) = 5 + sin(2 pi t): troughs at 4 N, floored at 4.5 N.
    "min_normal_force_sine": (
        ", duration: 2.0, force_profile: sine, force_amplitude: 1.0, "
        "force_period: 1.0, min_normal_force: 4.5", "",
        ("min_normal_force",)),
    # The flange torque peaks at ~0.58 N m (friction and inertia at the
    # tool's 0.14 m); 0.5 N m allowed.
    "wrench_torque": (", duration: 2.0",
                      "constraints: {wrench_torque_limit: 0.5}\n",
                      ("wrench_torque",)),
}

#: The constrained suite (the benchmark issue's four variants).
CONSTRAINED = ("wrench_force", "max_normal_force", "joint_positions",
               "centripetal_friction")
TASKS = ("line", "circle", "eight")
SUITES = {"tasks": TASKS, "constrained": CONSTRAINED}


def binding_case_config(name: str, horizon: int = 30,
                        solver_keys: str = "") -> str:
    """The config text of binding case ``name`` at ``horizon`` (with
    further ``solver_keys``, e.g. ``", time_limit: 600"``)."""
    cases = {**BINDING_CASES, **COMBINED_CASES, **PROFILE_CASES}
    if name not in cases:
        raise ValueError(f"unknown binding case {name!r} (one of "
                         f"{', '.join(sorted(cases))})")
    task, extra, _ = cases[name]
    return (f"task: {{path: circle, size: 0.025{task}}}\n"
            f"solver: {{horizon: {int(horizon)}{solver_keys}}}\n{extra}")


def case_config(name: str, horizon: int, solver_keys: str = "") -> str:
    """The config text of a suite's case (a task or a binding case) at
    ``horizon``, with further ``solver_keys``."""
    if name in TASKS:
        return (f"task: {{path: {name}}}\n"
                f"solver: {{horizon: {int(horizon)}{solver_keys}}}\n")
    return binding_case_config(name, horizon, solver_keys)


def suite_cases(suite: str) -> tuple[str, ...]:
    if suite not in SUITES:
        raise ValueError(f"--suite must be one of {', '.join(SUITES)} "
                         f"(got {suite!r})")
    return SUITES[suite]
