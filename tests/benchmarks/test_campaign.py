"""The randomized campaign: its draw, its wrench window, its summary and
one real case solved and judged."""

import numpy as np
import pytest

from drake_softcto.benchmarks import campaign
from drake_softcto.problem.config import load_config
from drake_softcto.problem.feasibility import GRAVITY, sliding_window


def test_the_draw_is_reproducible_and_covers_every_family():
    cases = campaign.draw_cases(60, seed=3)
    again = campaign.draw_cases(60, seed=3)
    assert [c.config for c in cases] == [c.config for c in again]
    assert {c.family for c in cases} == set(campaign.FAMILIES)
    for c in cases:
        p = c.parameters
        assert 50e3 <= p["youngs_modulus"] <= 300e3
        assert 0.2 <= p["friction"] <= 0.7
        assert 2.0 <= p["desired_normal_force"] <= 10.0
        assert p["horizon"] in (50, 100)
        task = c.config["task"]
        assert task["desired_normal_force"] < task["max_normal_force"]
        if c.family == "capped_profile" and task["force_profile"] == "sine":
            # The cap cuts the sine's peaks.
            assert task["max_normal_force"] < (
                task["desired_normal_force"] + task["force_amplitude"])
        if c.family == "capped_profile" and task["force_profile"] == "ramp":
            assert task["min_normal_force"] > (
                task["desired_normal_force"] + task["force_amplitude"])
    with pytest.raises(ValueError, match="--count"):
        campaign.draw_cases(0, seed=0)


def test_wrench_limits_bind_inside_the_sliding_window():
    """The drawn limit leaves a sliding normal force (window not empty)
    below the desired one (so the limit binds)."""
    cases = [c for c in campaign.draw_cases(40, seed=5)
             if c.family == "wrench_limit"][:2]
    assert cases
    for case in cases:
        fixed = campaign._fixed(case)
        config = load_config(text=_yaml(fixed))
        from drake_softcto.planning import make_problem

        problem = make_problem(config)
        window = sliding_window(config, problem.reference)
        assert not window.empty, window.message()
        assert window.high < config.task.desired_normal_force
        lo, hi = case.parameters["wrench_window_N"]
        assert lo <= config.constraints.wrench_force_limit <= max(lo, hi)


def test_joint_margins_keep_the_start_posture_feasible():
    """The infeasible draws of the first campaign (case_020 and case_036
    of seed 0: the margin excluded the fixed start posture) are capped so
    the start keeps START_ROOM to the new limits, and the case says so;
    every margin case of the draw keeps the start feasible."""
    from drake_softcto.paper import layout as L
    from drake_softcto.planning import make_problem

    cases = {c.name: c for c in campaign.draw_cases(100, seed=0)}
    margins = [c for c in cases.values() if c.family == "joint_margin"]
    capped = 0
    for case in margins:
        fixed = campaign._fixed(case)
        problem = make_problem(load_config(text=_yaml(fixed)))
        q0, sets = problem.reference.x[0, L.Q], problem.sets
        room = float(np.min(np.minimum(q0 - sets.q_lower,
                                       sets.q_upper - q0)))
        assert room >= campaign.START_ROOM - 1e-4, case.name
        capped += bool(case.parameters.get("margin_capped_by_start"))
    assert capped >= 2


def test_an_empty_window_is_named():
    config = load_config(text="constraints: {wrench_force_limit: 0.5}\n")

    class Reference:
        v_WE = np.array([[0.05, 0.0, 0.0]])

    window = sliding_window(config, Reference())
    assert window.empty
    weight = config.tool.mass * GRAVITY
    assert window.low == pytest.approx(weight - 0.5)
    assert "wrench_force_limit 0.5" in window.message()


def test_the_problems_give_the_empty_window_as_evidence():
    """The ADMM calls a stall ``infeasible`` only with this evidence:
    both models' problems return the window's message when it is empty
    and None when the limits leave a sliding force."""
    from drake_softcto.planning import make_problem

    tight = load_config(text="task: {path: line, duration: 1.0}\n"
                             "solver: {horizon: 20}\n"
                             "constraints: {wrench_force_limit: 0.5}\n")
    for kind in ("welded", "paper"):
        derivatives = "compiled" if kind == "welded" else "drake_autodiff"
        config = load_config(text=f"model: {{kind: {kind}, derivatives: "
                                  f"{derivatives}}}\n",
                             defaults=tight)
        evidence = make_problem(config).infeasibility_evidence()
        assert evidence is not None
        assert "wrench_force_limit 0.5 N leaves no sliding" in evidence
    loose = load_config(text="constraints: {wrench_force_limit: 50}\n",
                        defaults=tight)
    assert make_problem(loose).infeasibility_evidence() is None


def test_summary_flags_failures_and_false_positives():
    drawn = {"task": "line", "horizon": 50, "desired_normal_force": 5.0}
    rows = [
        {"name": "a", "family": "plain", "converged": True,
         "kkt": {"passed": True}, "status": "converged", "message": "",
         "replay": "a.yaml", "parameters": drawn},
        {"name": "b", "family": "wrench_limit", "converged": False,
         "kkt": {"passed": False}, "status": "max_iterations",
         "message": "limit", "replay": "b.yaml", "parameters": drawn},
        {"name": "c", "family": "plain", "converged": True,
         "kkt": {"passed": False}, "status": "converged", "message": "",
         "replay": "c.yaml", "parameters": drawn},
    ]
    section = campaign.summarize(rows, 3, 0, 1, 1.0, [])
    assert section["complete"] and section["done"] == 3
    partial = campaign.summarize(rows[:2], 3, 0, 1, 1.0, [],
                                 complete=False)
    assert not partial["complete"] and partial["done"] == 2
    assert section["converged_fraction"] == pytest.approx(2 / 3)
    assert section["wrench_and_capped_converged_fraction"] == 0.0
    assert section["converged_without_kkt_pass"] == ["c"]
    assert [f["name"] for f in section["failures"]] == ["b"]
    assert "b.yaml" in campaign.markdown(section)


def test_a_case_is_solved_judged_and_replayable(tmp_path):
    case = campaign.CampaignCase(
        "case_x", "plain", {"task": "line", "horizon": 20,
                            "desired_normal_force": 4.0},
        {"task": {"path": "line", "size": 0.03, "duration": 1.0,
                  "desired_normal_force": 4.0},
         "solver": {"horizon": 20}})
    row = campaign.solve_case(case, str(tmp_path))
    assert row["status"] != "error", row.get("traceback")
    assert row["kkt"] is not None
    assert row["converged"] == (row["status"] == "converged")
    if row["converged"]:
        assert row["kkt"]["passed"]
    replay = load_config(row["replay"])
    assert replay.solver.horizon == 20
    assert set(row["active_constraints"]) >= {"wrench_force", "effort"}


def _yaml(data: dict) -> str:
    import yaml

    return yaml.safe_dump(data)
