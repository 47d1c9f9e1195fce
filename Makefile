# bumpychute top-level Makefile. Every target installs what it needs (via `setup`).
PY := .venv/bin/python
SETUP_STAMP := .venv/.setup-done

.PHONY: setup build test test-long test-c test-py demo demo-check accuracy bench bench-hard bench-soft bench-lammps bench-yade bench-continuum study study-core study-cross study-quick calibration-data calibration calibration-fit clean

setup: $(SETUP_STAMP)
	@bash tools/site_pth.sh
$(SETUP_STAMP): tools/setup.sh
	@bash tools/setup.sh
	@touch $@

build: setup
	@$(MAKE) -s -C ed_c

# the C tests (one core) run beside pytest; their output is shown when both are done
test: build
	@set +e; log=$$(mktemp); $(MAKE) -s --no-print-directory test-c > $$log 2>&1 & c=$$!; \
	$(MAKE) -s --no-print-directory test-py; p=$$?; wait $$c; cc=$$?; cat $$log; rm -f $$log; \
	[ $$cc = 0 ] || echo "make test: the C tests failed" >&2; [ $$p = 0 ] && [ $$cc = 0 ]

test-c: build
	@$(MAKE) -s -C ed_c test

# in parallel, one worker per core (pytest-xdist); tests that share a fixture run on one worker.
# The tests marked `long` (docs/validation/test-time.md lists them and why) run in `make test-long`.
PYTEST_WORKERS ?= auto
test-py: build
	@$(PY) -m pytest -q -n $(PYTEST_WORKERS) --dist loadgroup --durations=15 -m "not long" tests

test-long: build
	@$(MAKE) -s -C ed_c test-long
	@$(PY) -m pytest -q -n $(PYTEST_WORKERS) --dist loadgroup --durations=15 -m long tests

demo: build
	@bash tools/demo.sh

# Every dataset of the demo's five files against the fingerprints in tests/data (their README says
# from which commit): a move of code must leave the demo the same to the bit
demo-check:
	@$(PY) tools/fingerprint.py $(addprefix $(or $(DEMO_OUT),out/demo)/,hard.h5 hard_dense.h5 soft_run.h5 soft.h5 continuum.h5) \
	  --check tests/data/demo_fingerprints/*.json

# The cheap accuracy and stability maps (docs/accuracy-maps.md) and their report
# section: about an hour on 2 cores; finished runs are reused.
accuracy: build
	@bash tools/accuracy.sh

bench: bench-hard bench-soft bench-lammps bench-continuum

# EDMD=DIR: a checkout of github FSmallenburg/EDMD, timed beside edchute (the bench builds a copy);
# BENCH_STATE=FILE: the steady 13.4 deg state of the steady chute case (else the demo's or its own)
bench-hard: build
	@EDMD='$(if $(EDMD),$(abspath $(EDMD)))' \
	$(if $(filter command line environment,$(origin BENCH_STATE)),BENCH_STATE='$(abspath $(BENCH_STATE))') \
	bash benchmarks/bench_hard.sh

# both soft engines on the paper's chute, warm-started from one hard steady state (made again
# when edchute is rebuilt: a new schema_version makes an old state unreadable)
BENCH_STATE := bench-out/hard_13.4.h5
# the soft benches' k, named: the demo's (the chute's own default is contract.physics.DEFAULT_K)
BENCH_SOFT_K := 2e5
ed_c/edchute:
	@$(MAKE) -s -C ed_c
$(BENCH_STATE): ed_c/edchute | build
	@mkdir -p bench-out
	@ed_c/edchute --theta 13.4 --seed 1 --until-steady --t-max 3000 --out $@ --overwrite --quiet
bench-soft: setup $(BENCH_STATE)
	@$(PY) benchmarks/bench_soft_engines.py --init $(BENCH_STATE) --k $(BENCH_SOFT_K)

# LAMMPS alone: cost per sphere and step at lx = lz = 10, 20, 40 (the state tiled), 1 and 2 MPI ranks
bench-lammps: setup $(BENCH_STATE)
	@$(PY) benchmarks/bench_lammps_scaling.py --init $(BENCH_STATE) --k $(BENCH_SOFT_K)
	@$(PY) benchmarks/bench_lammps_ranks.py --init $(BENCH_STATE) --k $(BENCH_SOFT_K)

# YADE alone: threads and dt divisors on a dense-flow state
bench-yade: setup
	@$(PY) benchmarks/bench_yade.py

bench-continuum: setup
	@$(PY) -m benchmarks.bench_continuum

# The study as a Snakemake workflow (workflow/README.md); finished steps are kept, a killed
# step is redone (after a hard kill, first: $(SNAKEMAKE) -s workflow/Snakefile --unlock).
SNAKEMAKE := .venv/bin/snakemake
# --rerun-triggers without "code": an edit of a rule's command does not redo finished steps (hours of
# simulation for a new flag or a comment); a changed config value (params), input or file time does
STUDY_FLAGS := -s workflow/Snakefile --cores 2 --rerun-incomplete --printshellcmds \
	--rerun-triggers mtime params input software-env

# each ends with the study's measured time by Snakemake's own records (workflow/scripts/study_times.py)
STUDY_TIMES := $(PY) workflow/scripts/study_times.py

# the soft engine of a study: auto (the default: the faster one installed, LAMMPS else YADE; the
# Snakefile decides and says so), yade or lammps (`make study-core SOFT_ENGINE=yade`). The output
# folder names the engine the study runs on (out/study-core-lammps, out/study-core-yade), asked of
# the same function (wf.py soft-engine), so the two engines' studies stand side by side
SOFT_ENGINE ?= auto

# $(call study_run,CONFIG FILES,OUT): run it into OUT-<engine>, then its measured time over the
# outputs it plans now
define study_run
	@e=$$($(PY) workflow/scripts/wf.py soft-engine $(SOFT_ENGINE)) && out=$(2)-$$e && \
	$(SNAKEMAKE) $(STUDY_FLAGS) --configfile $(1) --config soft_engine=$(SOFT_ENGINE) out=$$out && \
	{ $(SNAKEMAKE) -s workflow/Snakefile --configfile $(1) --config soft_engine=$(SOFT_ENGINE) out=$$out --summary > $$out/summary.tsv 2>/dev/null; } && \
	$(STUDY_TIMES) $$out --outputs $$out/summary.tsv --json $$out/study_times.json
endef

study: build
	$(call study_run,workflow/config/default.yaml workflow/config/thick.yaml,out/study)

study-core: build
	$(call study_run,workflow/config/core.yaml,out/study-core)

study-quick: build
	$(call study_run,workflow/config/quick.yaml,out/study-quick)

# the engines' cross-check on top of study-core, into its folder (its time is the added jobs')
study-cross: build
	$(call study_run,workflow/config/core.yaml workflow/config/cross.yaml,out/study-core)

# The continuum's calibration data: steady hard runs across hold-ups and angles, soft thick
# layers (workflow/calibration.smk); hours on 2 cores, resumable, not part of `make study`
calibration-data: build
	@$(SNAKEMAKE) -s workflow/calibration.smk --configfile workflow/config/calibration.yaml --cores 2 \
		--rerun-incomplete --printshellcmds --rerun-triggers mtime params input software-env

# The calibration the continuum ships (continuum/data/calibration.json, docs/calibration.md):
# `python -m continuum calibrate` on every steady profile of `make calibration-data`.
# `make calibration-fit` fits on the runs that exist so far (it lists the ones it skipped).
CALIBRATION_DATA ?= out/calibration
calibration: calibration-data
	@$(MAKE) -s --no-print-directory calibration-fit
calibration-fit: build
	@$(PY) workflow/scripts/wf.py steady-list --out $(CALIBRATION_DATA)/calibration_inputs.txt \
	  --skipped $(CALIBRATION_DATA)/skipped.txt $(wildcard $(CALIBRATION_DATA)/hard/*.h5 $(CALIBRATION_DATA)/thick/*_prof.h5)
	@$(PY) -m continuum calibrate $$(cat $(CALIBRATION_DATA)/calibration_inputs.txt) -o continuum/data/calibration.json

clean:
	@$(MAKE) -s -C ed_c clean
	rm -rf out bench-out
