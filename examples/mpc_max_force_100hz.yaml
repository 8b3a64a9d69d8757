# The maximum-normal-force case (sine 5 +/- 1 N under a 5.5 N cap, the
# circle) at 100 Hz with the integral action on the normal force
# (mpc.force_offset) against the plan's prediction (force_offset_error:
# plan), the plans' force bounds and the profile they track tightened by
# 0.02 N (force_margin), two DDP iterations an update and, while a plan
# is still over a force bound, up to six more ADMM iterations within 80 %
# of the period (feasibility_iterations): the closed loop within 2 % of
# the cap (5.598 N) and no plan over it by more than 1e-4 N in three runs
# of five on a fast hour (one or two of the task's first plans in the
# others, up to 47 mN; 68 % with one iteration and no margin;
# docs/results/mpc.md, "The plans within the cap" and after).
model: {kind: welded, derivatives: compiled}
task: {path: circle, force_profile: sine, force_amplitude: 1.0,
       max_normal_force: 5.5}
mpc: {period: 0.01, horizon: 25, iterations: 1, ddp_iterations: 2,
      force_offset: true, force_offset_time_constant: 0.1,
      force_offset_error: plan, force_margin: 0.02,
      feasibility_iterations: 6}
