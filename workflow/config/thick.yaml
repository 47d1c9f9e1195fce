# Sec. VI: the thick layers, an extra config layered on another one (snakemake merges them):
#   snakemake -s workflow/Snakefile --configfile workflow/config/default.yaml workflow/config/thick.yaml
# make study gives default.yaml and this file; add it to core.yaml the same way.
# Sec. VI: thick layers, soft only, k = 2e6 at 14.5 deg (the paper's Figs. 18-22). 18 and 24
# layers of the initial lattice: 1458 and 1944 spheres, H = 15 d and 20 d. The seed run at
# k = 2e5 pays for the spin-up and the approach (about 3x cheaper per time unit than 2e6).
thick:
  layers: [18, 24]
  theta: 14.5
  seed_k: "2e5"
  # the seed only carries the spin-up and the slow approach (its profiles are not used), so its
  # averaging window is 2 x 10 time units, not 5 x 100: it ends soon after the criterion holds.
  # Measured: at 24 layers KE/N still fell 1.7-2.8 % per 200 time units at t = 630-670
  seed_args: "--until-steady --t-max 2000 --block-length 10 --n-blocks 2"
  seed_tau: 1200                # cluster estimates: time units per run
  k: "2e6"
  run_args: "--until-steady --steady-window 100 --block-length 40 --t-max 1000"
  run_tau: 500
