"""Config loading: defaults, merging, errors naming the key, time grid."""

import pytest

from drake_softcto.problem.config import (
    DEFAULT_DURATIONS,
    ConfigError,
    config_to_yaml,
    load_config,
)


def test_defaults_and_partial_merge():
    c = load_config()
    assert c.task.path == "circle"
    assert c.solver.horizon == 100
    assert c.task.duration == DEFAULT_DURATIONS["circle"]
    assert c.solver.dt == pytest.approx(c.task.duration / 100)
    c = load_config(text="material: {youngs_modulus: 60000.0}\n"
                         "task: {path: eight}")
    assert c.material.youngs_modulus == 60000.0
    assert c.material.poisson_ratio == 0.49  # untouched default
    assert c.task.duration == DEFAULT_DURATIONS["eight"]


@pytest.mark.parametrize("text, expected", [
    ("task: {duration: 2.0}\nsolver: {horizon: 40}", (2.0, 40, 0.05)),
    ("solver: {horizon: 40, dt: 0.05}", (2.0, 40, 0.05)),
    ("task: {duration: 2.0}\nsolver: {dt: 0.05}", (2.0, 40, 0.05)),
    ("task: {duration: 2.0}\nsolver: {horizon: 40, dt: 0.05}",
     (2.0, 40, 0.05)),
])
def test_any_two_of_duration_horizon_dt(text, expected):
    c = load_config(text=text)
    assert (c.task.duration, c.solver.horizon) == expected[:2]
    assert c.solver.dt == pytest.approx(expected[2])


@pytest.mark.parametrize("text, names", [
    ("task: {pathh: line}", ["task.pathh", "task.path"]),
    ("materials: {}", ["materials"]),
    ("task: {path: square}", ["task.path"]),
    ("solver: {horizon: 2.5}", ["solver.horizon"]),
    ("material: {poisson_ratio: 0.7}", ["material.poisson_ratio"]),
    ("material: {youngs_modulus: -1.0}", ["material.youngs_modulus"]),
    ("tool: {radius: 0.0}", ["tool.radius"]),
    ("task: {duration: 2.0}\nsolver: {horizon: 40, dt: 0.1}",
     ["task.duration", "solver.horizon", "solver.dt"]),
    ("task: {duration: 2.0}\nsolver: {dt: 0.07}",
     ["task.duration", "solver.dt"]),
    ("material: {contact_model: hunt_crossley}",
     ["material.normal_stiffness"]),
    ("task: 3", ["task"]),
    ("task: [1, 2", ["YAML"]),
])
def test_bad_config_names_the_key(text, names):
    with pytest.raises(ConfigError) as error:
        load_config(text=text)
    for name in names:
        assert name in str(error.value)


def test_printed_default_config_loads_back_identically():
    c = load_config()
    again = load_config(text=config_to_yaml(c))
    assert again == c


def test_friction_regularization_speed_reaches_the_contact_law():
    from drake_softcto.problem.config import contact_parameters

    c = load_config(text="material: {friction_regularization_speed: 0.01}")
    assert contact_parameters(c).speed_regularization == 0.01
    assert contact_parameters(load_config()).speed_regularization == 1e-3
    with pytest.raises(ConfigError,
                       match=r"material.friction_regularization_speed must "
                             r"be in \[1e-05, 0.1\]"):
        load_config(text="material: {friction_regularization_speed: 0}")
