# The paper's study (issue 11): make study. Hours on 2 cores; the soft runs dominate.
# Every path is under `out`, relative to snakemake's working directory (--config out=DIR).
out: out/study
jobs: 2                   # runs at once inside one window step (each run is single-threaded)
python: ""                # "" = the Python snakemake runs on (.venv/bin/python under make)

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
  runtime_min: 60         # cluster estimate: ~22 runs of ~1 min, 2 at a time

continuum_window:         # python -m analysis window --model continuum (Johnson-Jackson wall)
  theta_range: [10, 25]
  step: 1
  runtime_min: 30

closures: [jr85, jenkins2007, gd99]   # continuum solve --base-bc measured at the window centre

soft:                     # python -m analysis window --model soft, one step per k
  k: ["2e5", "2e6"]
  k_listed: ["2e4", "2e7"]   # not run: add them to `k` to run them
  run_args: "--steady-window 100 --block-length 20"
  # cluster runtime estimates (soft_minutes in the Snakefile): tau_estimate time units per run
  # at the measured speed for 972 spheres on one thread (tau per minute).
  tau_estimate: 500
  tau_per_min: {"2e4": 35, "2e5": 11, "2e6": 4, "2e7": 1.3}
  runtime_margin: 1.5

dense:                    # the dense-start basin run at the window centre's angle (edchute)
  run_args: "--spin-up-ke 0 --t-start 10 --until-steady --t-max 1000"
  runtime_min: 10
