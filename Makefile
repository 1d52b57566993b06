# coaldiff - header-only C99 library; this Makefile builds its examples, tests
# and benchmarks. Override CC, CFLAGS, LDFLAGS, PREFIX, BUILD as usual:
#   make test CC=clang CFLAGS="-std=c99 -O1 -g -fsanitize=address,undefined"
CC      ?= cc
CFLAGS  ?= -std=c99 -O2 -Wall -Wextra -Wpedantic
LDFLAGS ?=
LDLIBS  ?= -lm
GSL_LIBS ?= -lgsl -lgslcblas
# the thread tests (test_coaldiff_threads, test_lbm_omp) and bench_threads are built with these
OPENMP_FLAGS ?= -fopenmp
PREFIX  ?= /usr/local
BUILD   ?= build

HEADERS  = coaldiff.h dem.h lbm.h
SUPPORT  = $(wildcard examples/support/*.h)
EXAMPLES = sheet cylinder minimal crush crush_fluid dp_cost calibrate laguerre crush3d crush3d_fluid
TESTS    = test_writers test_coaldiff test_coaldiff_float test_coaldiff_faults test_coaldiff_threads test_coaldiff_ghosts test_integrators test_extremes test_extremes_mech test_cylinder test_dem test_dem3d test_dem_mechanics test_geometry test_lbm test_lbm_float test_lbm_ibb test_lbm_omp test_cells test_cells_float test_packings test_determinism test_checkpoint test_lbm_halo test_lbm_halo_float test_lbm3d test_lbm3d_float test_lbm3d_coupling test_dem_domain test_dem_domain_float test_coaldiff_deep test_coaldiff_deep_float test_coaldiff_deep_omp
BENCHES  = bench_links bench_dem bench_scene bench_lbm bench_lbm_float bench_lbm_native bench_lbm_native_float bench_cells bench_lbm3d bench_threads

EXAMPLE_BINS = $(addprefix $(BUILD)/,$(EXAMPLES))
TEST_BINS    = $(addprefix $(BUILD)/,$(TESTS))
BENCH_BINS   = $(addprefix $(BUILD)/,$(BENCHES))

.PHONY: all examples tests benches run test bench install uninstall clean deps tradeoff fuzz crush crush-fluid dp-cost calibrate laguerre drag-array mpi crush3d crush3d-fluid

all: examples tests benches

examples: $(EXAMPLE_BINS) $(BUILD)/tradeoff $(BUILD)/tradeoff_fluid
tests: deps $(TEST_BINS)
benches: $(BENCH_BINS) $(BUILD)/crush_fluid

$(BUILD):
	mkdir -p $(BUILD)

$(BUILD)/%: examples/%.c $(HEADERS) $(SUPPORT) examples/crush_scene.h examples/sample_file.h examples/crush_restart.h examples/crush_ckpt.h examples/sheet_scene.h | $(BUILD)
	$(CC) $(CFLAGS) -I. $< -o $@ $(LDFLAGS) $(LDLIBS)

# The sheet test on any packing (examples/cells_scene.h), shared by calibrate and laguerre.
$(BUILD)/calibrate: examples/calibrate.c examples/cells_scene.h coaldiff.h $(SUPPORT) | $(BUILD)
	$(CC) $(CFLAGS) -I. $< -o $@ $(LDFLAGS) $(LDLIBS)

$(BUILD)/laguerre: examples/laguerre.c examples/cells_scene.h $(HEADERS) $(SUPPORT) | $(BUILD)
	$(CC) $(CFLAGS) -I. $< -o $@ $(LDFLAGS) $(LDLIBS)

# The crushed core in 3D (examples/crush3d_scene.h; its cells through cells_scene.h).
$(BUILD)/crush3d: examples/crush3d.c examples/crush3d_scene.h examples/crush3d_run.h examples/crush3d_restart.h examples/crush_ckpt.h examples/cells_scene.h $(HEADERS) $(SUPPORT) | $(BUILD)
	$(CC) $(CFLAGS) -I. $< -o $@ $(LDFLAGS) $(LDLIBS)

# The same core inside a D3Q19 gas, coupled both ways (lbm.h's 3D section).
$(BUILD)/crush3d_fluid: examples/crush3d_fluid.c examples/crush3d_scene.h examples/crush3d_run.h examples/cells_scene.h $(HEADERS) $(SUPPORT) | $(BUILD)
	$(CC) $(CFLAGS) -I. $< -o $@ $(LDFLAGS) $(LDLIBS)

$(BUILD)/test_packings: tests/test_packings.c tests/check.h examples/cells_scene.h $(HEADERS) $(SUPPORT) | $(BUILD)
	$(CC) $(CFLAGS) -I. $< -o $@ $(LDFLAGS) $(LDLIBS)

$(BUILD)/test_%: tests/test_%.c tests/check.h tests/cd_test_util.h tests/dem_test_util.h tests/lbm_ref.h tests/lbm_inplace.h tests/lbm_track.h tests/lbm_walk.h $(HEADERS) $(SUPPORT) | $(BUILD) tests/lbm_ref3d.h tests/lbm_inplace3d.h
	$(CC) $(CFLAGS) -I. $< -o $@ $(LDFLAGS) $(GSL_LIBS) $(LDLIBS)

# dem.h's sub-domains in float: the double test compiled with DEM_REAL float.
$(BUILD)/test_dem_domain_float: tests/test_dem_domain.c

# lbm.h's sub-grids in float: the double test compiled with LBM_REAL float.
$(BUILD)/test_lbm_halo_float: tests/test_lbm_halo.c

# lbm.h's threads: the in-place scenes with 1 and 2 threads, bit for bit.
$(BUILD)/test_lbm_omp: tests/test_lbm_omp.c tests/check.h tests/lbm_ref.h tests/lbm_inplace.h tests/lbm_track.h tests/lbm_walk.h lbm.h | $(BUILD) tests/lbm_ref3d.h tests/lbm_inplace3d.h
	$(CC) $(CFLAGS) $(OPENMP_FLAGS) -I. $< -o $@ $(LDFLAGS) $(LDLIBS)

# The MPI examples (examples/mpi_*.c): built with $(MPICC) when it is installed
# (Debian libopenmpi-dev), skipped with a message when not; the headers include no MPI
# header, only these host programs do; OpenMPI's mpicc is told to use $(CC). Each example
# adds itself to MPI_PROGS here.
MPICC ?= mpicc
MPI_PROGS =
MPI_PROGS += $(BUILD)/mpi_sheet $(BUILD)/mpi_lbm $(BUILD)/mpi_crush
mpi:
	@mkdir -p $(BUILD); if ! printf '#include <mpi.h>\nint main(void) { return 0; }\n' | \
	  OMPI_CC=$(CC) $(MPICC) -x c - -o $(BUILD)/.mpi_probe >/dev/null 2>&1; then \
	  echo "make mpi: $(MPICC) with mpi.h not found, the MPI examples are not built (apt-get install libopenmpi-dev)"; \
	elif [ -n "$(strip $(MPI_PROGS))" ]; then $(MAKE) --no-print-directory $(MPI_PROGS); fi

$(BUILD)/mpi_%: examples/mpi_%.c $(HEADERS) $(SUPPORT) examples/crush_scene.h examples/sample_file.h examples/sheet_scene.h | $(BUILD)
	OMPI_CC=$(CC) $(MPICC) $(CFLAGS) -I. $< -o $@ $(LDFLAGS) $(LDLIBS)

# The benchmarks (bench/): every one prints "bench: NAME VALUE UNIT [roofline=PCT%]"
# lines through bench/bench_util.h, which also appends them to the file named by BENCH_CSV.
BENCH_UTIL = bench/bench_util.h

# The steps' bits for 1, 2 and 3 OpenMP threads.
$(BUILD)/test_coaldiff_threads: tests/test_coaldiff_threads.c tests/check.h $(HEADERS) | $(BUILD)
	$(CC) $(CFLAGS) $(OPENMP_FLAGS) -I. $< -o $@ $(LDFLAGS) $(LDLIBS)

# cd_advance's deep Euler passes against one step at a time, with 1 and 2 threads.
$(BUILD)/test_coaldiff_deep_omp: tests/test_coaldiff_deep_omp.c tests/test_coaldiff_deep.c tests/check.h $(HEADERS) | $(BUILD)
	$(CC) $(CFLAGS) $(OPENMP_FLAGS) -I. $< -o $@ $(LDFLAGS) $(LDLIBS)
$(BUILD)/test_coaldiff_deep_float: tests/test_coaldiff_deep.c

# Distributed runs without MPI: two ranks of one sheet in two threads.
$(BUILD)/test_coaldiff_ghosts: tests/test_coaldiff_ghosts.c tests/check.h $(HEADERS) | $(BUILD)
	$(CC) $(CFLAGS) -pthread -I. $< -o $@ $(LDFLAGS) $(LDLIBS)

$(BUILD)/bench_links: bench/bench_links.c bench/bench_links_float.c bench/link_bench.h bench/link_bench_body.h $(BENCH_UTIL) $(HEADERS) | $(BUILD)
	$(CC) $(CFLAGS) -I. bench/bench_links.c bench/bench_links_float.c -o $@ $(LDFLAGS) $(LDLIBS)

# Float and double in one program: two translation units (coaldiff.h has one CD_REAL each).
$(BUILD)/tradeoff: examples/tradeoff.c examples/tradeoff_float.c examples/tradeoff_scene.h $(HEADERS) $(SUPPORT) | $(BUILD)
	$(CC) $(CFLAGS) -I. examples/tradeoff.c examples/tradeoff_float.c -o $@ $(LDFLAGS) $(LDLIBS)

$(BUILD)/tradeoff_fluid: examples/tradeoff_fluid.c examples/tradeoff_fluid_float.c examples/tradeoff_fluid_scene.h lbm.h $(SUPPORT) | $(BUILD)
	$(CC) $(CFLAGS) -I. examples/tradeoff_fluid.c examples/tradeoff_fluid_float.c -o $@ $(LDFLAGS) $(LDLIBS)

# Speed against accuracy: the sheet and the cylinder (every integrator, step and
# resolution, ~10 s), then the fluid (BGK, TRT, float, resolution, tau, ~40 s).
tradeoff: $(BUILD)/tradeoff $(BUILD)/tradeoff_fluid
	$(BUILD)/tradeoff
	$(BUILD)/tradeoff_fluid

# What small D_p costs at a fixed mechanical step, per integrator: the sheet and the crushing scene (~35 s).
dp-cost: $(BUILD)/dp_cost
	$(BUILD)/dp_cost

# D_m of a packing along each axis, the uniform rule against the Laguerre cells (about a second):
# ./build/calibrate --geometry FILE for your own packing.
calibrate: $(BUILD)/calibrate
	$(BUILD)/calibrate --geometry examples/data/dem2d_r4_t40.cdg

# Issue 12's verification: random packings (sheet), the regular lattices, the cylinder and the
# sphere against Crank (90 s of CPU, most of it packing the 3D samples and the largest cylinder;
# ./build/laguerre --big 1 adds the 3D packings 40 diameters thick, --part lattice runs the
# lattices alone in a second).
laguerre: $(BUILD)/laguerre
	$(BUILD)/laguerre

# Figure 6 in 3D: the bonded cylindrical core crushed between two platens while it desorbs.
crush3d: $(BUILD)/crush3d
	$(BUILD)/crush3d

# The crushed 3D core inside a D3Q19 gas, coupled both ways (a few minutes).
crush3d-fluid: $(BUILD)/crush3d_fluid
	$(BUILD)/crush3d_fluid

# The paper's Figure 6: the bonded sample crushed while it desorbs, with its defaults.
crush: $(BUILD)/crush
	$(BUILD)/crush

# Laguerre cells: time per particle of the pairs and the cells (./build/bench_cells [--big]).
$(BUILD)/bench_cells: bench/bench_cells.c coaldiff.h $(BENCH_UTIL) | $(BUILD)
	$(CC) $(CFLAGS) -I. bench/bench_cells.c -o $@ $(LDFLAGS) $(LDLIBS)

$(BUILD)/bench_dem: bench/bench_dem.c bench/bench_sample.h $(BENCH_UTIL) $(HEADERS) | $(BUILD)
	$(CC) $(CFLAGS) -I. bench/bench_dem.c -o $@ $(LDFLAGS) $(LDLIBS)

# What each feature of the crushing scene costs (features switched off one at a time).
$(BUILD)/bench_scene: bench/bench_scene.c bench/bench_sample.h $(BENCH_UTIL) $(HEADERS) | $(BUILD)
	$(CC) $(CFLAGS) -I. bench/bench_scene.c -o $@ $(LDFLAGS) $(LDLIBS)

$(BUILD)/bench_lbm: bench/bench_lbm.c lbm.h $(BENCH_UTIL) | $(BUILD)
	$(CC) $(CFLAGS) -I. bench/bench_lbm.c -o $@ $(LDFLAGS) $(LDLIBS)

# D3Q19 (lbm_step3d): the fast kernel, the walls' rows and the general path.
$(BUILD)/bench_lbm3d: bench/bench_lbm3d.c lbm.h $(BENCH_UTIL) | $(BUILD)
	$(CC) $(CFLAGS) -I. bench/bench_lbm3d.c -o $@ $(LDFLAGS) $(LDLIBS)
$(BUILD)/bench_lbm3d_native: bench/bench_lbm3d.c lbm.h $(BENCH_UTIL) | $(BUILD)
	$(CC) $(CFLAGS) -O3 -march=native -I. -DBENCH_LBM3D_TAG='"_native"' bench/bench_lbm3d.c -o $@ $(LDFLAGS) $(LDLIBS)
$(BUILD)/bench_lbm3d_native_float: bench/bench_lbm3d.c lbm.h $(BENCH_UTIL) | $(BUILD)
	$(CC) $(CFLAGS) -O3 -march=native -I. -DLBM_REAL=float -DBENCH_LBM3D_TAG='"_native"' bench/bench_lbm3d.c -o $@ $(LDFLAGS) $(LDLIBS)

# Strong scaling from 1 to 2 OpenMP threads of every threaded kernel (link kernel and
# integrators, lbm_step, lbm_psm_map, dem_step, its rebuild) against the bandwidth of 1
# and 2 threads (lines *_serial, *_threads1, *_threads2, *_speedup; about 60 s). OPENMP_FLAGS=
# (empty) builds it without OpenMP: it then says so and prints no figure.
# The serial build of the same kernels (bench_threads_serial.c, without OpenMP) is linked in.
$(BUILD)/bench_threads: bench/bench_threads.c bench/bench_threads_serial.c bench/bench_threads.h bench/bench_threads_kernels.h bench/bench_sample.h $(BENCH_UTIL) $(HEADERS) | $(BUILD)
	$(CC) $(CFLAGS) -I. -c bench/bench_threads_serial.c -o $(BUILD)/bench_threads_serial.o
	$(CC) $(CFLAGS) $(OPENMP_FLAGS) -I. bench/bench_threads.c $(BUILD)/bench_threads_serial.o -o $@ $(LDFLAGS) $(LDLIBS)

$(BUILD)/bench_lbm_float: bench/bench_lbm.c lbm.h $(BENCH_UTIL) | $(BUILD)
	$(CC) $(CFLAGS) -I. -DLBM_REAL=float bench/bench_lbm.c -o $@ $(LDFLAGS) $(LDLIBS)

# The same with this machine's vector instructions (-march=native): what the LBM kernel
# reaches when the compiler may use AVX2 and FMA (lines lbm_*_native).
$(BUILD)/bench_lbm_native: bench/bench_lbm.c lbm.h $(BENCH_UTIL) | $(BUILD)
	$(CC) $(CFLAGS) -march=native -I. -DBENCH_LBM_TAG='"native"' bench/bench_lbm.c -o $@ $(LDFLAGS) $(LDLIBS)

$(BUILD)/bench_lbm_native_float: bench/bench_lbm.c lbm.h $(BENCH_UTIL) | $(BUILD)
	$(CC) $(CFLAGS) -march=native -I. -DLBM_REAL=float -DBENCH_LBM_TAG='"native"' bench/bench_lbm.c -o $@ $(LDFLAGS) $(LDLIBS)

# The drag of each disk boundary of lbm.h (staircase, PSM, interpolated bounce-back) on a
# square array against Sangani and Acrivos, and Schaefer-Turek 2D-1 (a few minutes; the
# full sweep: build/drag_array --full). Writes out/drag_array.csv.
$(BUILD)/drag_array: examples/drag_array.c examples/drag_scene.h lbm.h | $(BUILD)
	$(CC) $(CFLAGS) -I. $< -o $@ $(LDFLAGS) $(LDLIBS)

$(BUILD)/test_lbm_ibb: tests/test_lbm_ibb.c tests/check.h examples/drag_scene.h lbm.h | $(BUILD)
	$(CC) $(CFLAGS) -I. $< -o $@ $(LDFLAGS) $(LDLIBS)

drag-array: $(BUILD)/drag_array
	@mkdir -p out
	$(BUILD)/drag_array

# The paper's Figure 7: the crushing scene inside a D2Q9 gas, coupled both ways (~1 minute).
crush-fluid: $(BUILD)/crush_fluid
	$(BUILD)/crush_fluid

# The main job: the paper's plane-sheet calibration, then the cylinder, with their defaults.
run: $(BUILD)/sheet $(BUILD)/cylinder
	$(BUILD)/sheet
	$(BUILD)/cylinder

# Installs GSL (tests only) when missing, then builds and runs every test
# (tests/test_threads.sh also builds the OpenMP versions of dem.h's and coaldiff.h's thread tests with $(CC) -fopenmp).
deps:
	@sh tools/ensure-gsl.sh

test: tests
test: $(BUILD)/sheet $(BUILD)/cylinder $(BUILD)/minimal $(BUILD)/tradeoff $(BUILD)/dp_cost
test: $(BUILD)/crush $(BUILD)/crush_fluid $(BUILD)/tradeoff_fluid $(BUILD)/calibrate $(BUILD)/laguerre $(BUILD)/crush3d mpi $(BUILD)/crush3d_fluid
	@sh tests/run.sh $(TEST_BINS) tests/test_examples.sh:$(BUILD) tests/test_examples_crush.sh:$(BUILD) tests/test_examples_cells.sh:$(BUILD) tests/test_threads.sh:$(BUILD) tests/test_config.sh:$(BUILD) tests/test_geometry_examples.sh:$(BUILD) tests/test_cmake.sh:$(BUILD) tests/test_restart.sh:$(BUILD) tests/test_vtk_readback.sh:$(BUILD) tests/test_crush3d.sh:$(BUILD) tests/test_crush3d_io.sh:$(BUILD) tests/test_mpi.sh:$(BUILD) tests/test_crush3d_fluid.sh:$(BUILD)

# Every benchmark and peer comparison (a few minutes): each figure a "bench:" line, and
# all of them in out/bench.csv (name,value,unit,roofline_pct; the file is started
# afresh and every program appends to it through BENCH_CSV). A peer code that is not
# installed is skipped with a "# " line.
bench: export BENCH_CSV := $(CURDIR)/out/bench.csv
bench: benches
	@mkdir -p out && echo 'name,value,unit,roofline_pct' >out/bench.csv && date +%s >$(BUILD)/bench_t0
	@echo "# make bench: $$(date -u '+%Y-%m-%d %H:%M UTC'), $$(nproc 2>/dev/null || echo '?') cores, load average (1, 5, 15 min) $$(cut -d' ' -f1-3 /proc/loadavg 2>/dev/null || echo unknown)"
	@sh bench/run.sh $(BUILD)/bench_links
	@sh bench/run.sh $(BUILD)/bench_dem
	@sh bench/run.sh $(BUILD)/bench_scene
	@echo "# crush_fluid to t = 10 (the coupled scene's cost split; make crush-fluid runs it to 25)"
	@d=$$(mktemp -d) && $(BUILD)/crush_fluid --t-end 10 --out $$d 2>/dev/null | grep -E '^bench:' | sh bench/bench_util.sh filter; rm -rf $$d
	@sh bench/run.sh $(BUILD)/bench_lbm
	@sh bench/run.sh $(BUILD)/bench_lbm_float
	@sh bench/run.sh $(BUILD)/bench_lbm_native
	@sh bench/run.sh $(BUILD)/bench_lbm_native_float
	@sh bench/run.sh $(BUILD)/bench_lbm3d
	@OMP_WAIT_POLICY=passive sh bench/run.sh $(BUILD)/bench_threads
	@sh bench/run.sh $(BUILD)/bench_cells --big
	@sh bench/peers/esys_crush.sh $(BUILD)/bench_dem
	@sh bench/peers/liggghts_sheet.sh
	@sh bench/peers/voro_cells.sh
	@echo "# make bench: $$(($$(date +%s) - $$(cat $(BUILD)/bench_t0))) s, load average at the end $$(cut -d' ' -f1-3 /proc/loadavg 2>/dev/null || echo unknown); $$(($$(wc -l <out/bench.csv) - 1)) figures in out/bench.csv"

# Fuzzes for FUZZ_TIME seconds each (default 60) with libFuzzer (clang), one target
# after the other: the geometry reader (tests/fuzz_geometry.c; new inputs go to
# $(BUILD)/fuzz_corpus, tests/data seeds it and is never changed), then the public
# API of the three headers (tests/fuzz_api.c; $(BUILD)/fuzz_api_corpus, seeded by the
# inputs in tests/fuzz_api_cases: one per part of the API and the inputs of faults
# found and fixed). Both halt on the first report of ASan or
# UBSan (-fno-sanitize-recover=all) and on any broken invariant.
FUZZ_TIME ?= 60
FUZZ_CC   ?= clang
FUZZ_FLAGS = -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all -I.
fuzz: | $(BUILD)
	mkdir -p $(BUILD)/fuzz_corpus $(BUILD)/fuzz_api_corpus
	$(FUZZ_CC) $(FUZZ_FLAGS) tests/fuzz_geometry.c -o $(BUILD)/fuzz_geometry
	$(FUZZ_CC) $(FUZZ_FLAGS) tests/fuzz_api.c -o $(BUILD)/fuzz_api -lm
	$(BUILD)/fuzz_geometry -max_total_time=$(FUZZ_TIME) -timeout=5 -print_final_stats=1 $(BUILD)/fuzz_corpus tests/data
	$(BUILD)/fuzz_api -max_total_time=$(FUZZ_TIME) -timeout=20 -max_len=2048 -len_control=20 -print_final_stats=1 \
	  $(BUILD)/fuzz_api_corpus tests/fuzz_api_cases

# make install: the three headers into $(PREFIX)/include, the geometry reader and the
# output writers (SUPPORT_INSTALL, from examples/support) into $(PREFIX)/include/coaldiff
# (hosts include <coaldiff/geometry.h>; they include each other by "name.h", which
# works in both places), and coaldiff.pc. The .pc file is written for the PREFIX of
# this very install (never a stale copy). CMakeLists.txt installs the same files
# and a CMake package (coaldiffConfig.cmake).
SUPPORT_INSTALL = examples/support/geometry.h examples/support/vtk.h examples/support/png.h examples/support/svg.h
install: | $(BUILD)
	printf 'prefix=%s\nincludedir=$${prefix}/include\n\nName: coaldiff\nDescription: header-only C99 gas diffusion, DEM and LBM kernels\nVersion: 0.1.0\nCflags: -I$${includedir}\nLibs: -lm\n' '$(PREFIX)' > $(BUILD)/coaldiff.pc
	install -d $(DESTDIR)$(PREFIX)/include/coaldiff $(DESTDIR)$(PREFIX)/lib/pkgconfig
	install -m 644 $(HEADERS) $(DESTDIR)$(PREFIX)/include/
	install -m 644 $(SUPPORT_INSTALL) $(DESTDIR)$(PREFIX)/include/coaldiff/
	install -m 644 $(BUILD)/coaldiff.pc $(DESTDIR)$(PREFIX)/lib/pkgconfig/

uninstall:
	rm -f $(addprefix $(DESTDIR)$(PREFIX)/include/,$(HEADERS)) $(DESTDIR)$(PREFIX)/lib/pkgconfig/coaldiff.pc
	rm -f $(addprefix $(DESTDIR)$(PREFIX)/include/coaldiff/,$(notdir $(SUPPORT_INSTALL)))
	-rmdir $(DESTDIR)$(PREFIX)/include/coaldiff 2>/dev/null

clean:
	rm -rf $(BUILD)
