# The core of the paper's study, aimed at 30 minutes on 2 cores: make study-core.
# The hard window (2 seeds), soft k = 2e4, 2e5, 2e6 and 2e7 warm-started at its centre (and at
# its edges for 2e5), the continuum window and closures, the dense-start run, and the report.
# Without the accuracy maps and the thick layers (default.yaml has them: make study).
out: out/study-core-{soft_engine}
jobs: 2
python: ""
scene_args: ""
holdup: 9.72

hard:
  theta_range: [12, 15]
  step: 0.5
  tol: 0.1
  seeds: 2
  run_args: ""
  reference_args: "--n-blocks 20 --dt-sample 0.5"
  runtime_min: 60

continuum_window:
  theta_range: [10, 25]
  step: 1
  runtime_min: 30

closures: [jr85, jenkins2007, gd99]

soft_engine: auto        # the faster one installed (LAMMPS, else YADE); or yade, lammps (make study-core SOFT_ENGINE=yade)

# the other engine at the window centre (the report's engine cross-validation, accuracy/engines.json):
# not part of the core; `make study-cross` adds config/cross.yaml, which names its k
cross_engine:
  k: []

soft:
  k: ["2e4", "2e5", "2e6", "2e7"]
  edges_k: ["2e5"]
  error_target: 2         # % on every bulk quantity: each k's divisor and window from the maps (default.yaml says how)
  budget_args: "--n-blocks 5 --steady-window 100 --wait 300"
  run_args: ""
  tau_estimate: 400
  tau_per_min:            # per engine; where each figure comes from: default.yaml
    yade: {"2e4": 90, "2e5": 40, "2e6": 21, "2e7": 8.4}
    lammps: {"2e4": 305, "2e5": 185, "2e6": 112, "2e7": 57}
  runtime_margin: 1.5

dense:
  run_args: "--spin-up-ke 0 --t-start 10 --until-steady --t-max 1000"
  runtime_min: 10

# the stiffness map from the runs above: a hard run at the soft centre's own θ, and every
# k's error against it with the fit N_c ~ k^p (the other maps: default.yaml)
accuracy:
  maps: [averaging, stiffness]
