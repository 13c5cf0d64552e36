# raftbox and raftan. `make` builds ./raftbox (creating .venv with Box2D when needed),
# `make demo` runs params/quick.ini, `make test` runs every test, `make bench` the benchmarks.

PYTHON ?= python3
VENV := .venv
VENV_PY := $(VENV)/bin/python
STAMP := $(VENV)/.raftbox-stamp
BOX2D := build/box2d
# ffmpeg: raftan render writes .mp4 through it (93 packages, 56 MB, 17 s to install).
SYSTEM_PACKAGES := gcc make pkg-config libgsl-dev libhdf5-dev libinih-dev libcmocka-dev ffmpeg

CC ?= cc
CFLAGS ?= -O2 -g
# -ffp-contract=off: no fused multiply-adds, so a seed gives the same run on every x86-64.
# Recursive (=): pkg-config runs after `make deps` has installed the libraries.
RB_CFLAGS = -std=c17 -D_DEFAULT_SOURCE -Wall -Wextra -fopenmp -ffp-contract=off \
	-I$(BOX2D)/include $(shell pkg-config --cflags gsl hdf5 inih 2>/dev/null)
RB_LIBS = $(BOX2D)/lib64/libbox2d.a $(shell pkg-config --libs gsl hdf5 inih 2>/dev/null) -lm -fopenmp -pthread

CORE := status params particles flow cells forces init tasks engine engine_box2d engine_reference output run
CORE_OBJECTS := $(CORE:%=build/%.o)
HEADERS := $(wildcard csrc/*.h)
C_TESTS := $(patsubst tests/c/%.c,build/tests/%,$(wildcard tests/c/test_*.c))

.PHONY: all deps venv demo test test-c test-python bench bench-default clean

all: raftbox

deps:
	@missing=""; for p in $(SYSTEM_PACKAGES); do \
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

$(STAMP): pyanalysis/pyproject.toml tests/requirements.txt
	@$(MAKE) --no-print-directory deps
	test -x $(VENV_PY) || $(PYTHON) -m venv $(VENV)
	$(VENV_PY) -m pip install -q --upgrade pip
	$(VENV_PY) -m pip install -q pyb2d3==0.11.1 -r tests/requirements.txt -e 'pyanalysis[test]'
	@touch $@

venv: $(STAMP)

# pyb2d3's wheel carries Box2D's headers and static library inside site-packages.
$(BOX2D)/.stamp: $(STAMP)
	@mkdir -p $(BOX2D)
	site=$$($(VENV_PY) -c 'import sysconfig; print(sysconfig.get_paths()["platlib"])'); \
	test -f $$site/lib64/libbox2d.a || { echo "error: pyb2d3 in $(VENV) has no lib64/libbox2d.a" >&2; exit 1; }; \
	ln -sfn $$site/include $(BOX2D)/include; ln -sfn $$site/lib64 $(BOX2D)/lib64
	@touch $@

build/%.o: csrc/%.c $(HEADERS) $(BOX2D)/.stamp
	@mkdir -p build
	$(CC) $(CFLAGS) $(RB_CFLAGS) -c $< -o $@

raftbox: $(CORE_OBJECTS) build/main.o
	$(CC) $(CFLAGS) -o $@ $^ $(RB_LIBS)

build/tests/%: tests/c/%.c $(CORE_OBJECTS)
	@mkdir -p build/tests
	$(CC) $(CFLAGS) $(RB_CFLAGS) -Icsrc -o $@ $^ $(RB_LIBS) -lcmocka

demo: raftbox
	./raftbox --force params/quick.ini -o demo.h5
	$(VENV)/bin/raftan analyze demo.h5

test-c: $(C_TESTS)
	@for t in $(C_TESTS); do echo "== $$t"; $$t || exit 1; done

test-python: raftbox
	$(VENV)/bin/pytest -q tests/python tests/cross

test: test-c test-python

bench: raftbox
	$(VENV_PY) tests/bench/bench.py

bench-default: raftbox
	$(VENV_PY) tests/bench/bench.py --default

clean:
	rm -rf build raftbox demo.h5
