# The paper's study: make study. Hours on 2 cores; the soft runs dominate.
# Every path is under `out`, relative to snakemake's working directory (--config out=DIR).
out: out/study-{soft_engine}
jobs: 2                   # runs at once inside one window step (each run is single-threaded)
python: ""                # "" = the Python snakemake runs on (.venv/bin/python under make)
# the soft engine: auto (the faster one installed: LAMMPS, else YADE), yade or lammps; the same
# chute, protocol and run file. {soft_engine} in `out` is the engine the study runs on
soft_engine: auto

# The scene: options given to every particle run (hard window, soft window, dense run); "" is
# the paper's 972 spheres (12 layers on a 10 x 10 base). `holdup` must match it (the continuum
# window's particles per unit base area, n_flow / (lx lz)).
scene_args: ""
holdup: 9.72

hard:                     # python -m analysis window --model hard
  theta_range: [12, 15]
  step: 0.5
  tol: 0.1
  seeds: 2
  run_args: ""            # extra edchute options, e.g. "--t-max 2000"
  reference_args: "--n-blocks 20 --dt-sample 0.5"  # the hard run at the soft runs' θ (report, stiffness map): 20 x 100, sampled every 0.5 (its 20000 frames at 0.1 made the report's MSD, all frames as origins, the report's longest step)
  runtime_min: 60         # cluster estimate: ~22 runs of ~1 min, 2 at a time

continuum_window:         # python -m analysis window --model continuum (Johnson-Jackson wall)
  theta_range: [10, 25]
  step: 1
  runtime_min: 30

closures: [jr85, jenkins2007, gd99]   # continuum solve --base-bc measured at the window centre

soft:                     # python -m analysis window --model soft, one step per k
  # the paper's four stiffnesses (Figs. 4-11; N_c ~ k^p, Fig. 5) at the hard window's centre
  k: ["2e4", "2e5", "2e6", "2e7"]
  edges_k: ["2e5"]        # these k also run at the window's lower and upper edges (soft window)
  # The error budget: each k's time-step divisor and averaging window are planned for this
  # target, % on every bulk quantity (v_x, T, nu, P, Gamma; python -m analysis budget,
  # analysis/studies/error_budget.py): the binary-collision map of the study's engine bounds the
  # time step's bias, the averaging map (one long hard run at the window's centre) gives the
  # statistical error against the window length, the two add in quadrature, and the cheapest
  # divisor x window that meets the target is taken (soft_plan.json; the report shows both maps).
  # Without error_target the run_args below must give the counts themselves (config/quick.yaml).
  error_target: 2
  budget_args: "--n-blocks 5 --steady-window 100 --wait 300"   # 5 blocks; the criterion's 100 first; up to 300 more to turn steady
  run_args: ""            # other soft chute options (not the planned --dt-divisor, --block-length, --n-blocks, --steady-window, --t-max)
  # cluster runtime estimates (soft_minutes in the Snakefile): tau_estimate time units per run
  # at the measured speed for 972 spheres on one thread (tau per minute).
  tau_estimate: 500
  # Per engine (the engine each step runs: the study's, or cross_engine's for its centre runs).
  # YADE: measured at divisor 15 in make study-core (2026-12-16, 2-3 runs on 2 cores; AMD EPYC
  # Zen 3, family 25, AVX2): 90, 34-44, 21, 8.4.
  # LAMMPS: measured per k (benchmarks/bench_soft_engines.py, 2026-12-25, AMD EPYC Zen 5, family
  # 26, AVX-512, quiet machine; run loop with its export, docs/validation/engines.md): 305, 261,
  # 112, 57 time units per minute, LAMMPS/YADE 3.6, 4.6, 5.9, 7.9 there. Each figure below is the
  # smaller of that and YADE's figure above times that ratio (2e5: 40 x 4.62 = 185), so that
  # neither machine's estimate is too short.
  tau_per_min:
    yade: {"2e4": 90, "2e5": 40, "2e6": 21, "2e7": 8.4}
    lammps: {"2e4": 305, "2e5": 185, "2e6": 112, "2e7": 57}
  runtime_margin: 1.5
  # MPI ranks of each LAMMPS soft run (lammps_scripts/chute.py --ranks; YADE runs are one process).
  # 1: the runs of a step side by side, one core each, which on a 2-core machine is all there is
  # to win (docs/validation/engines.md, "The chute on several ranks"); more for a scene that
  # outgrows a core (the thick layers, a wide cell) on a machine with cores to spare.
  ranks: 1

dense:                    # the dense-start basin run at the window centre's angle (edchute)
  run_args: "--spin-up-ke 0 --t-start 10 --until-steady --t-max 1000"
  runtime_min: 10

# The accuracy and stability maps (python -m analysis accuracy; docs/accuracy-maps.md).
# The soft time-step map runs divisors 10 ... 140 at each k from the soft centre run of the
# nearest k; divisor 140 at k = 2e7 is the study's longest single run (~3 h on one thread).
accuracy:
  soft_dt_k: ["2e5", "2e6", "2e7"]
  soft_dt_divisors: [10, 15, 20, 35, 70, 140]   # one job each (rule acc_soft_dt_run); the largest is the reference
  soft_dt_args: ""              # more options of accuracy soft-dt, e.g. "--t-end 110"
  soft_dt_runtime_min: {"2e5": 90, "2e6": 250, "2e7": 800}
  binary_k: ["2e5", "2e6", "2e7"]
  dem_k: ["2e5", "2e6", "2e7"]  # the DEM stability limit (divisors 1 ... 5, 20 time units each) per k
  averaging_t_end: 5000
  tc_runtime_min: 30

# Sec. VI's thick layers: config/thick.yaml, given after this file (make study does).
