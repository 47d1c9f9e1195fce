# The engines' cross-check, given after config/core.yaml (make study-cross): the other soft engine
# (YADE beside LAMMPS, or LAMMPS beside YADE) at the window's centre for these k, from the same hard
# steady state, time step and window as the study's own runs (soft_plan.json); the report's engine
# cross-validation (accuracy/engines.json). It needs both engines installed. Into the same folder as
# make study-core, so that the core's steps are kept and only the cross-check runs.
cross_engine:
  k: ["2e5", "2e6", "2e7"]
