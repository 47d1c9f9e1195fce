# Snakemake profile for a SLURM cluster (snakemake-executor-plugin-slurm):
#
#   .venv/bin/pip install snakemake-executor-plugin-slurm
#   snakemake -s workflow/Snakefile --configfile workflow/config/default.yaml \
#             --profile workflow/profiles/slurm
#
# Each rule becomes one SLURM job; a window step runs `jobs` (config) simulations at once, one
# thread each, so it asks for that many CPUs (threads -> cpus_per_task). Set your account and
# partition below if your cluster needs them (or --default-resources slurm_account=...).
#
# Runtime estimates (resources.runtime, minutes), measured here, single thread, 972 spheres:
#   hard (ed_c/edchute): ~2000 tau in ~50 s, i.e. ~1 min per run. The hard window is a scan of
#     7 angles x 2 seeds plus ~2 bisection steps per edge and seed: ~22 runs, 2 at a time
#     -> ~15 min; asked for: 60 (hard.runtime_min in the config).
#   soft (chute.py, dt divisor 15), per engine: soft.tau_per_min in the config (time units per
#     minute, 972 spheres, one thread; where each figure comes from: config/default.yaml). YADE
#     ~90, 40, 21, 8.4 at k = 2e4 ... 2e7, measured in make study-core; LAMMPS ~305, 185, 112, 57,
#     measured per k (docs/validation/engines.md). A divisor that soft.error_target plans below 15
#     takes fewer steps, and these are then upper estimates. One soft window step runs
#     3 warm-started runs (lower edge, centre, upper edge) 2 at a time, each until steady
#     (--steady-window 100 + 5 blocks of 40, often longer): its runtime is computed per k and per
#     engine (the study's, or cross_engine's for its centre runs) by soft_minutes() in the
#     Snakefile from soft.tau_estimate (500 tau), tau_per_min and soft.runtime_margin (1.5):
#     YADE k = 2e5 -> 38 min, 2e6 -> 36, 2e7 -> 90; LAMMPS 7, 6, 15. A step cut by the time
#     limit is redone on the next `snakemake` call, and the window CLI reuses (or continues,
#     chute.py --continue) its runs.
#   soft_engine: auto (the configs' default) is decided where snakemake reads the config: the
#     login node, and again by every job on its node. Where the nodes may not have the login
#     node's engines, name it: --config soft_engine=lammps (or yade).
#
# MPI ranks: a soft run is one process with one thread unless the config's soft.ranks asks for
# more (LAMMPS only: lammps_scripts/chute.py --ranks N starts `mpirun -np N` itself, inside the
# job). The soft rules set their own tasks and cpus_per_task (the Snakefile's soft_tasks): with
# one rank a job is one task on `threads` CPUs (a soft_window job runs `jobs` runs side by side);
# with N ranks it is jobs x N tasks of one CPU each, which OpenMPI's mpirun takes as its slots,
# and an MPI job (resource mpi: the command runs in the job itself, not in an `srun -n1` step of
# one task, which would confine every rank to that task's CPU).
# Each run's runtime estimate stays the one-rank figure (soft.tau_per_min): a cluster is asked for
# no less time than one rank needs.
#
#   continuum window: 16 angles x 3 closures, a few s each -> 30; continuum solve, soft
#     profiles, centre: minutes (10); report: 30; dense run: 1000 tau at most -> 10.

executor: slurm
jobs: 50                   # SLURM jobs queued or running at once
latency-wait: 60           # shared file systems: wait for outputs to appear
rerun-incomplete: true     # a job killed by its time limit is redone
rerun-triggers: [mtime, params, input, software-env]   # not "code": as the make targets (workflow/README.md)
printshellcmds: true
retries: 1                 # once more (e.g. after a node failure); the CLIs reuse finished runs

default-resources:
  # slurm_account: myproject   # unset: the plugin asks sacctmgr for your default account
  # slurm_partition: compute   # unset: the cluster's default partition
  mem_mb: 2000             # per job (a window step: all its runs; a hard run needs ~100 MB)
  runtime: 30

set-threads:
  centre: 1
  soft_profile: 1
  continuum_solve: 1
  continuum_window: 1
  dense_run: 1
  report: 1

set-resources:
  # hard_window and soft_window take runtime from the config (hard.runtime_min, soft_minutes()).
  soft_window:
    mem_mb: 4000           # 2 soft runs of 972 spheres at once (tasks: the rule's, soft.ranks)
  continuum_window:
    runtime: 30
  continuum_solve:
    runtime: 10
  soft_profile:
    runtime: 15
    mem_mb: 8000           # a profile reads all snapshots and contacts of one run
  dense_run:
    runtime: 10
  centre:
    runtime: 5
  report:
    runtime: 30
    mem_mb: 8000
  # the accuracy maps: each acc_soft_dt_run takes its share of accuracy.soft_dt_runtime_min (per k,
  # in proportion to its divisor: soft_dt_run_minutes in the Snakefile); the
  # thick-layer runs from thick_minutes() (seed_tau / run_tau at the study's engine's
  # soft.tau_per_min x 12 / layers)
  thick_profile:
    runtime: 20
    mem_mb: 12000          # 1944 spheres: a profile reads ~2x the snapshots of a 972-sphere run
  acc_stiffness:
    mem_mb: 4000
  hard_soft_centre:
    runtime: 15            # one hard run, warm start, until steady (~1 min measured)
