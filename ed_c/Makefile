# ed_c: event-driven hard-sphere chute.  make [all] | test | bench | clean
# Sources in src/, the C unit tests in tests/; the program is built here as ./edchute, the tools and
# test binaries in build/ (with build/pair_kernel.h, the pair-time kernel the build chose).  The
# benchmark script lives in ../benchmarks/bench_hard.sh.
CC      ?= gcc
# ARCH: the machine's vector units for the batched pair-time kernel; -ffp-contract=off keeps every
# a*b+c unfused, so results are bit-identical with any ARCH (make ARCH= for a portable binary)
ARCH    ?= $(shell $(CC) -march=native -E -x c /dev/null >/dev/null 2>&1 && echo -march=native)
CFLAGS  := -std=c11 -O3 $(ARCH) -ffp-contract=off -Wall -Wextra -Werror -fno-math-errno
# PAIR_KERNEL: the batched pair-time kernel (scalar, avx2 or vec8; all bit-identical); empty: the
# build times them on this machine (build/pk_calib, a few seconds) and takes the fastest
PAIR_KERNEL ?=
H5FLAGS := $(shell pkg-config --cflags --libs hdf5 2>/dev/null || echo -I/usr/include/hdf5/serial -L/usr/lib/x86_64-linux-gnu/hdf5/serial -lhdf5)
B       := build
S       := src
T       := tests
CORE    := $(addprefix $(S)/,roots.c rng.c calendar.c cells.c collide.c state.c sim.c meas.c steady.c init_state.c box_start.c overlap.c)
HDR     := $(addprefix $(S)/,ed.h geom.h state.h roots.h rng.h meas.h sim.h calendar.h cells.h collide.h run.h steady.h init_state.h box_start.h overlap.h)
# the program around the core: output, command line, run protocol, main loop, what the binary is
PROG    := $(addprefix $(S)/,h5out.c options.c protocol.c progress.c loop.c buildinfo.c fatal.c wallclock.c main.c)
PHDR    := $(addprefix $(S)/,h5out.h options.h protocol.h progress.h loop.h buildinfo.h fatal.h wallclock.h)

.PHONY: all test test-long bench clean
all: edchute $(B)/steady_verdict

$(B):
	@mkdir -p $(B)

# the kernel choice is redone when the flags or PAIR_KERNEL change (build/pair_kernel.cfg)
KCFG := $(CC) $(CFLAGS) PAIR_KERNEL=$(PAIR_KERNEL)
$(shell mkdir -p $(B); echo '$(KCFG)' | cmp -s - $(B)/pair_kernel.cfg || echo '$(KCFG)' > $(B)/pair_kernel.cfg)
$(B)/pk_calib: $(CORE) $(S)/pk_calib.c $(HDR) | $(B)
	$(CC) $(CFLAGS) -o $@ $(CORE) $(S)/pk_calib.c -lm
$(B)/pair_kernel.h: $(B)/pk_calib $(B)/pair_kernel.cfg
	./$(B)/pk_calib $(PAIR_KERNEL) > $@.tmp && mv $@.tmp $@

# ED_CFLAGS: the flags, for --build-info (a macro only buildinfo.c reads)
edchute: $(CORE) $(PROG) $(HDR) $(PHDR) $(B)/pair_kernel.h | $(B)
	$(CC) $(CFLAGS) -DED_CFLAGS='"$(CFLAGS)"' -include $(B)/pair_kernel.h -o $@ $(CORE) $(PROG) $(H5FLAGS) -lm

$(B)/steady_verdict: $(S)/steady.c $(S)/steady_cli.c $(S)/steady.h | $(B)
	$(CC) $(CFLAGS) -o $@ $(S)/steady.c $(S)/steady_cli.c -lm

$(B)/test_edchute: $(CORE) $(T)/test_edchute.c $(HDR) | $(B)
	$(CC) $(CFLAGS) -I$(S) -o $@ $(CORE) $(T)/test_edchute.c -lm

$(B)/test_edchute_san: $(CORE) $(T)/test_edchute.c $(HDR) | $(B)
	$(CC) $(CFLAGS) -I$(S) -O1 -g -fsanitize=address,undefined -fno-sanitize-recover=all -o $@ $(CORE) $(T)/test_edchute.c -lm

# the module layering (no include cycle, each module's functions declared in its own header):
# ../tools/c_layers.py, which also lists the layers
test: edchute $(B)/steady_verdict $(B)/test_edchute $(B)/test_edchute_san
	@python3 ../tools/c_layers.py $(S) --check
	@./$(B)/test_edchute
	@./$(B)/test_edchute_san --quick

# the C checks run longer than `make test` runs them (docs/validation/test-time.md)
test-long: edchute $(B)/test_edchute
	@./$(B)/test_edchute --long chute_overlap

bench: edchute
	@bash ../benchmarks/bench_hard.sh

clean:
	rm -rf $(B) edchute
