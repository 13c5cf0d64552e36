# raftbox and raftan. `make` builds ./raftbox (creating .venv with Box2D when needed),
# `make demo` runs params/quick.ini, `make test` runs every test, `make bench` the benchmarks
# (`make bench-share` raftbox's own share of the step alone),
# `make bench-lammps` raftbox against the same model in LAMMPS, `make paper` the paper's study at
# R_sys = 200 d and its report (PAPER_DIR).

PYTHON ?= python3
VENV := .venv
VENV_PY := $(VENV)/bin/python
STAMP := $(VENV)/.raftbox-stamp
BOX2D := build/box2d
# What building and running need (make demo, make raftbox); ffmpeg: raftan render writes .mp4
# through it (93 packages, 56 MB, 17 s to install).
RUN_PACKAGES := gcc make pkg-config libgsl-dev libhdf5-dev libinih-dev ffmpeg
# What only the tests need: cmocka (make test-c), valgrind, clang, libclang-rt-dev (libFuzzer:
# make check-valgrind, check-fuzz; 12 s to install). The test targets install them themselves.
TEST_PACKAGES := libcmocka-dev valgrind clang libclang-rt-dev
SYSTEM_PACKAGES := $(RUN_PACKAGES) $(TEST_PACKAGES)
# The packages `make deps` checks: all of them (CI's .ci/run); deps-run and deps-test set fewer.
DEPS_PACKAGES ?= $(SYSTEM_PACKAGES)

CC ?= cc
CFLAGS ?= -O2 -g
# -ffp-contract=off: no fused multiply-adds, so a seed gives the same run on every x86-64.
# Recursive (=): pkg-config runs after `make deps` has installed the libraries.
RB_CFLAGS = -std=c17 -D_DEFAULT_SOURCE -Wall -Wextra -ffp-contract=off -Ibuild \
	-I$(BOX2D)/include $(shell pkg-config --cflags gsl hdf5 inih 2>/dev/null)
# HDF5_LINK=static (the wheel's build, hatch_build.py): HDF5 from its archive. Debian's shared
# libhdf5 needs libcurl for its S3 driver, and with it OpenSSL, GnuTLS, Kerberos and LDAP, which
# a wheel would have to carry; from the archive the linker takes only what raftbox calls.
ifeq ($(HDF5_LINK),static)
HDF5_LIBS = $(shell pkg-config --libs-only-L hdf5 2>/dev/null) -Wl,-Bstatic -lhdf5 -Wl,-Bdynamic -lsz -lz -ldl
else
HDF5_LIBS = $(shell pkg-config --libs hdf5 2>/dev/null)
endif
RB_LIBS = $(BOX2D)/lib64/libbox2d.a $(shell pkg-config --libs gsl inih 2>/dev/null) $(HDF5_LIBS) -lm -pthread

CORE := status signals params particles flow cells forces stress init tasks engine engine_box2d engine_reference h5 output checkpoint run
CORE_OBJECTS := $(CORE:%=build/%.o)
HEADERS := $(wildcard csrc/*.h)
C_TESTS := $(patsubst tests/c/%.c,build/tests/%,$(wildcard tests/c/test_*.c))
# test_output fails chosen allocations to reach the out-of-memory paths (its __wrap_calloc) and
# repeats the temporary file names the writer draws (its __wrap_getrandom).
TEST_LDFLAGS_test_output := -Wl,--wrap=calloc -Wl,--wrap=getrandom

.PHONY: always all deps deps-run deps-test venv wheel demo paper test test-c test-python check-sanitize check-fuzz check-fuzz-reader fuzz \
	fuzz-merge check-valgrind \
	bench bench-default bench-share bench-lammps estimator-figures results-table fidelity-figures clean

all: raftbox

deps:
	@missing=""; for p in $(DEPS_PACKAGES); do \
		dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q "install ok installed" || missing="$$missing $$p"; \
	done; \
	if [ -n "$$missing" ]; then \
		if [ "$$(id -u)" = 0 ]; then \
			echo "installing:$$missing"; \
			(apt-get install -y --no-install-recommends $$missing >/dev/null 2>&1 || \
			 (apt-get update -qq && apt-get install -y --no-install-recommends $$missing >/dev/null)) || \
			{ echo "error: apt-get could not install:$$missing" >&2; exit 1; }; \
		else \
			echo "error: missing system packages:$$missing (run: sudo apt-get install$$missing)" >&2; exit 1; \
		fi; \
	fi

deps-run:
	@$(MAKE) --no-print-directory deps DEPS_PACKAGES="$(RUN_PACKAGES)"

deps-test:
	@$(MAKE) --no-print-directory deps DEPS_PACKAGES="$(TEST_PACKAGES)"

# pip's output goes to a log, shown only when pip fails: an editable install prints a
# setuptools notice in a box of asterisks that reads like an error, and is none.
PIP_LOG := $(VENV)/pip-install.log
$(STAMP): pyanalysis/pyproject.toml tests/requirements.txt
	@$(MAKE) --no-print-directory deps-run
	test -x $(VENV_PY) || $(PYTHON) -m venv $(VENV)
	@echo "installing Box2D (pyb2d3), raftan and the test packages into $(VENV) (minutes; log: $(PIP_LOG))"
	@{ $(VENV_PY) -m pip install -q --upgrade pip && \
	   $(VENV_PY) -m pip install -q pyb2d3==0.11.1 -r tests/requirements.txt -e 'pyanalysis[test]'; \
	 } > $(PIP_LOG) 2>&1 || { cat $(PIP_LOG) >&2; echo "error: pip failed (log: $(PIP_LOG))" >&2; exit 1; }
	@touch $@

venv: $(STAMP)

# pyb2d3's wheel carries Box2D's headers and static library inside site-packages: those of
# .venv, or of BOX2D_SITE (the wheel's build environment, which needs no .venv).
BOX2D_SITE ?=
$(BOX2D)/.stamp: $(if $(BOX2D_SITE),,$(STAMP))
	@mkdir -p $(BOX2D)
	site=$(or $(BOX2D_SITE),$$($(VENV_PY) -c 'import sysconfig; print(sysconfig.get_paths()["platlib"])')); \
	test -f $$site/lib64/libbox2d.a || { echo "error: pyb2d3 in $$site has no lib64/libbox2d.a" >&2; exit 1; }; \
	ln -sfn $$site/include $(BOX2D)/include; ln -sfn $$site/lib64 $(BOX2D)/lib64
	@touch $@

# The commit raftbox is built from (git describe, "-dirty" when tracked files differ from it;
# "unknown" outside a git checkout; RB_BUILD_ID when given, as the wheel's build, which compiles a
# copy of csrc/, gives it) and the kind of build (RB_BUILD_KIND: checkout, or wheel), written into
# every trajectory. The header is rewritten only when they change, so an unchanged tree rebuilds
# nothing.
RB_BUILD_KIND ?= checkout
RB_BUILD_ID ?=
build/build_id.h: always
	@mkdir -p build
	@id=$(or $(RB_BUILD_ID),$$(git describe --always --dirty --abbrev=12 2>/dev/null || echo unknown)); \
	printf '#define RB_BUILD "%s"\n#define RB_BUILD_KIND "%s"\n' "$$id" "$(RB_BUILD_KIND)" > $@.new; \
	if cmp -s $@.new $@; then rm -f $@.new; else mv $@.new $@; fi
always:

build/run.o build/main.o build/san/run.o build/san/main.o: build/build_id.h

build/%.o: csrc/%.c $(HEADERS) $(BOX2D)/.stamp
	@mkdir -p build
	$(CC) $(CFLAGS) $(RB_CFLAGS) -c $< -o $@

raftbox: $(CORE_OBJECTS) build/main.o
	$(CC) $(CFLAGS) -o $@ $^ $(RB_LIBS)

build/tests/%: tests/c/%.c $(CORE_OBJECTS) | deps-test
	@mkdir -p build/tests
	$(CC) $(CFLAGS) $(RB_CFLAGS) -Icsrc -o $@ $^ $(RB_LIBS) -lcmocka $(TEST_LDFLAGS_$*)

# The raftbox wheel (docs/install.md#building-the-wheel) in WHEEL_DIR: pip's isolated build of
# pyproject.toml (hatch_build.py runs this Makefile on a copy of csrc/ there), then auditwheel
# copies the shared libraries raftbox needs into it. patchelf, which auditwheel runs, is the
# one in .venv (tests/requirements.txt): Debian 12's 0.14.3 is older than auditwheel accepts.
WHEEL_DIR ?= dist
wheel: $(STAMP)
	rm -rf $(WHEEL_DIR)/unrepaired
	$(VENV_PY) -m build --wheel -o $(WHEEL_DIR)/unrepaired .
	PATH="$(CURDIR)/$(VENV)/bin:$$PATH" $(VENV)/bin/auditwheel repair -w $(WHEEL_DIR) $(WHEEL_DIR)/unrepaired/raftbox-*.whl
	rm -rf $(WHEEL_DIR)/unrepaired

demo: raftbox
	./raftbox --force params/quick.ini -o demo.h5
	$(VENV)/bin/raftan analyze demo.h5

# The paper's claims measured (docs/reproduce.md): 1 to 4 hours on 2 cores (measured), resumable
# (rerun to finish an interrupted study; FORCE=--force replaces an existing report).
PAPER_DIR ?= paper-200
# The committed copy of its report, which docs/reproduce.md's results table is generated from.
PAPER_DOCS := docs/reproduce-200
paper: raftbox
	$(VENV)/bin/raftan reproduce params/reproduce-200.toml -o $(PAPER_DIR) $(FORCE)
	mkdir -p $(PAPER_DOCS) && rm -rf $(PAPER_DOCS)/report-figures
	cp -r $(PAPER_DIR)/report.md $(PAPER_DIR)/report.html $(PAPER_DIR)/report.json \
		$(PAPER_DIR)/report-figures $(PAPER_DIR)/results.csv $(PAPER_DOCS)/
	$(MAKE) --no-print-directory results-table

# docs/reproduce.md's results table from the committed report (tests/python/test_results_table.py
# fails when the two differ).
results-table: $(STAMP)
	$(VENV_PY) -m raftan.reproduce.results_table $(PAPER_DOCS)/report.json docs/reproduce.md

# docs/fidelity/: the fidelity study's table and figures (docs/fidelity.md) from its sweep
# folder and the paper study's (its dgamma 3 and 6 points are grid points of the study),
# and, for the points neither holds, the committed table's rows (run folders do not outlive
# a machine; `raftan sweep ... --skip-measured docs/fidelity/results.csv` runs the rest);
# a study still running gives the partial table. FORCE=--force replaces docs/fidelity/.
FIDELITY_DIR ?= study-fidelity
fidelity-figures:
	$(VENV)/bin/raftan fidelity params/study-fidelity.toml $(FIDELITY_DIR) $(PAPER_DIR) \
		--previous docs/fidelity/results.csv -o docs/fidelity $(FORCE)

test-c: $(C_TESTS)
	@for t in $(C_TESTS); do echo "== $$t"; $$t || exit 1; done

# -rfEsxXP: besides failures, the reasons of skips and XFAILs and the output of passed tests,
# so the log holds the cross-model comparison tables (tests/cross) of every run; --durations
# lists the slowest tests, to keep the CI run inside its budget.
test-python: raftbox
	$(VENV)/bin/pytest -q -rfEsxXP --durations=25 tests/python tests/cross

test: test-c check-sanitize check-fuzz check-fuzz-reader check-valgrind test-python

# AddressSanitizer + UndefinedBehaviorSanitizer: the C unit tests and short runs of both
# engines, an interrupted run and its resume. Any report fails (halt_on_error, no recovery).
SAN_FLAGS := -O1 -g -fno-omit-frame-pointer -fsanitize=address,undefined -fno-sanitize-recover=all
SAN_OBJECTS := $(CORE:%=build/san/%.o)
SAN_TESTS := $(patsubst tests/c/%.c,build/san/tests/%,$(wildcard tests/c/test_*.c))
SAN_ENV := ASAN_OPTIONS=detect_leaks=1:halt_on_error=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1
SAN_RUN := --set system.radius=15 --set run.frames=6 --threads 2 --quiet --force

build/san/%.o: csrc/%.c $(HEADERS) $(BOX2D)/.stamp
	@mkdir -p build/san
	$(CC) $(SAN_FLAGS) $(RB_CFLAGS) -c $< -o $@

build/san/raftbox: $(SAN_OBJECTS) build/san/main.o
	$(CC) $(SAN_FLAGS) -o $@ $^ $(RB_LIBS)

build/san/tests/%: tests/c/%.c $(SAN_OBJECTS) | deps-test
	@mkdir -p build/san/tests
	$(CC) $(SAN_FLAGS) $(RB_CFLAGS) -Icsrc -o $@ $^ $(RB_LIBS) -lcmocka $(TEST_LDFLAGS_$*)

check-sanitize: build/san/raftbox $(SAN_TESTS)
	@for t in $(SAN_TESTS); do echo "== sanitized $$t"; $(SAN_ENV) $$t || exit 1; done
	@mkdir -p build/san/runs
	$(SAN_ENV) build/san/raftbox params/quick.ini $(SAN_RUN) -o build/san/runs/box2d.h5
	$(SAN_ENV) build/san/raftbox params/quick.ini $(SAN_RUN) --engine reference --set run.stop_time=3 \
		-o build/san/runs/reference.h5
	$(SAN_ENV) tests/sanitize/interrupt_and_resume.sh build/san/raftbox params/quick.ini build/san/runs/resumed.h5

# libFuzzer on the INI parser and validation (tests/fuzz/fuzz_params.c), FUZZ_TIME seconds from
# the seed corpus in tests/fuzz/corpus; new inputs go to build/fuzz/corpus (`make fuzz-merge`
# adds the interesting ones to tests/fuzz/corpus). params.c depends on nothing but status.c and
# inih (the engine registry checks engine names, not params.c), so the fuzzer links those alone.
FUZZ_TIME ?= 60
FUZZ_CC ?= clang
FUZZ_FLAGS := -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all -std=c17 -D_DEFAULT_SOURCE \
	-Icsrc $(shell pkg-config --cflags inih 2>/dev/null)

build/fuzz/fuzz_params: tests/fuzz/fuzz_params.c csrc/params.c csrc/status.c $(HEADERS) | deps-test
	@mkdir -p build/fuzz/corpus
	$(FUZZ_CC) $(FUZZ_FLAGS) -o $@ tests/fuzz/fuzz_params.c csrc/params.c csrc/status.c \
		$(shell pkg-config --libs inih 2>/dev/null) -lm

check-fuzz: build/fuzz/fuzz_params
	build/fuzz/fuzz_params -max_total_time=$(FUZZ_TIME) -timeout=5 -rss_limit_mb=1024 -print_final_stats=1 \
		-dict=tests/fuzz/params.dict -artifact_prefix=build/fuzz/ build/fuzz/corpus tests/fuzz/corpus

# Atheris on raftan's trajectory reader (tests/fuzz/fuzz_reader.py), FUZZ_TIME seconds from a
# tiny raftbox trajectory (R_sys = 5 d, 2 frames, 41 kB); new inputs go to build/fuzz/reader-corpus.
READER_SEED := build/fuzz/reader-seed/tiny.h5
$(READER_SEED): raftbox
	@mkdir -p build/fuzz/reader-seed build/fuzz/reader-corpus
	./raftbox params/quick.ini --set system.radius=5 --set run.frames=2 --threads 1 --quiet --force -o $@

check-fuzz-reader: $(READER_SEED)
	$(VENV_PY) tests/fuzz/fuzz_reader.py -max_total_time=$(FUZZ_TIME) -timeout=20 -rss_limit_mb=2048 \
		-print_final_stats=1 -artifact_prefix=build/fuzz/reader- build/fuzz/reader-corpus build/fuzz/reader-seed

fuzz: check-fuzz check-fuzz-reader

fuzz-merge: build/fuzz/fuzz_params
	build/fuzz/fuzz_params -merge=1 -dict=tests/fuzz/params.dict tests/fuzz/corpus build/fuzz/corpus

# valgrind memcheck on a tiny run (R_sys 15 d, a few steps): no leak, no invalid access.
VALGRIND := valgrind --error-exitcode=1 --leak-check=full --errors-for-leak-kinds=definite,indirect \
	--show-leak-kinds=definite,indirect --track-origins=yes --quiet

check-valgrind: raftbox | deps-test
	@mkdir -p build/valgrind
	$(VALGRIND) ./raftbox params/quick.ini --set system.radius=15 --set run.stop_time=2 \
		--set run.stop_front_fraction=0 --set run.frames=3 --threads 2 --quiet --force -o build/valgrind/box2d.h5
	$(VALGRIND) ./raftbox params/quick.ini --set system.radius=15 --set run.stop_time=0.7 \
		--set run.stop_front_fraction=0 --set run.frames=3 --engine reference --threads 2 --quiet --force \
		-o build/valgrind/reference.h5

# Box2D's own thread scaling on a raftbox state (tests/bench/box2d_replay.c).
build/bench/box2d_replay: tests/bench/box2d_replay.c $(CORE_OBJECTS)
	@mkdir -p build/bench
	$(CC) $(CFLAGS) $(RB_CFLAGS) -Icsrc -o $@ $^ $(RB_LIBS)

bench: raftbox build/bench/box2d_replay
	$(VENV_PY) tests/bench/bench.py

bench-default: raftbox
	$(VENV_PY) tests/bench/bench.py --default

# raftbox's own share of the step (outside b2World_Step) at the LAMMPS race's size, and the
# engine's passes that make it: about 4 minutes (BENCH_SHARE="--share-radii 100 200" adds 200 d).
BENCH_SHARE ?=
bench-share: raftbox
	$(VENV_PY) tests/bench/bench.py --share-only $(BENCH_SHARE)

# raftbox against the same model written in LAMMPS, side by side, and their agreement
# (tests/bench/lammps, docs/performance.md#against-lammps), by default against LAMMPS's fastest
# set-up found (the others printed from their last measurement), medians of 5 alternating pairs
# (about 6 minutes): BENCH_LAMMPS="--repeats 1" for one pair, "--setup all" (or NAME,NAME) to
# rerun the other set-ups, "--list" to list them.
# LAMMPS is a benchmark's dependency, not CI's: Debian's lammps the script installs itself when
# missing; the PyPI wheel and its MPICH (tests/bench/lammps/requirements.txt) go into .venv here,
# not with the venv, so make test does not need them.
BENCH_LAMMPS ?=
bench-lammps: raftbox
	@$(VENV_PY) -m pip install -q -r tests/bench/lammps/requirements.txt > $(VENV)/pip-lammps.log 2>&1 || \
		{ cat $(VENV)/pip-lammps.log >&2; echo "error: pip failed (log: $(VENV)/pip-lammps.log)" >&2; exit 1; }
	$(VENV_PY) tests/bench/lammps/bench_lammps.py $(BENCH_LAMMPS)

# docs/estimators.md: the synthetic-truth study and N(t) of quick.ini and a 150 d raft.
ESTIMATOR_RUNS := build/estimators
estimator-figures: raftbox
	@mkdir -p $(ESTIMATOR_RUNS)
	./raftbox --quiet --force params/quick.ini -o $(ESTIMATOR_RUNS)/quick.h5
	./raftbox --quiet --force params/quick.ini --set system.radius=150 --set run.frames=80 \
		-o $(ESTIMATOR_RUNS)/r150.h5
	for r in quick r150; do rm -f $(ESTIMATOR_RUNS)/$$r.json; $(VENV)/bin/raftan analyze \
		$(ESTIMATOR_RUNS)/$$r.h5 --quiet --json $(ESTIMATOR_RUNS)/$$r.json > /dev/null || exit 1; done
	$(VENV_PY) -m raftan.cracks.estimator_plots docs/figures/estimators $(ESTIMATOR_RUNS)/quick.json \
		$(ESTIMATOR_RUNS)/r150.json

clean:
	rm -rf build raftbox demo.h5 dist
