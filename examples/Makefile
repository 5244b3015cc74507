# Builds a generated mmgen solver as a static and a shared library, the
# closed-loop example (closed_loop.c) against each of them, and the
# sampled-data loop (sampled_loop.c: fixed rate, saturation, noise, delay).
#
#   make                                   solver ../generated/mm_N4_n3_q7_z7, output in build/
#   make run                               export the paper scenario (mmgen export-params) and run it
#   make run PARAMS=my.txt                 run a parameter file of your own
#   make run MMGEN=/path/to/mmgen          the mmgen that exports the scenario (default: the one on
#                                          PATH, else the repository's ../.venv/bin/mmgen)
#   make run-sampled PERIOD=0.01 LIMIT=10  the paper scenario, sampled every 0.01 with |u| <= 10
#   make SOLVER_DIR=out/mm_N2_n2_q1_z1     another generated solver (any folder mmgen wrote)
#   make BUILD_DIR=/tmp/mm CC=clang CFLAGS="-O3 -march=native"
#
# Outputs: $(BUILD_DIR)/lib<solver>.a, lib<solver>.so, closed_loop (linked
# with the static library), closed_loop_shared (with the shared one) and
# sampled_loop (static).
# Every .c file in SOLVER_DIR is part of the solver library.

SOLVER_DIR ?= ../generated/mm_N4_n3_q7_z7
BUILD_DIR ?= build
CFLAGS ?= -std=c99 -O2 -Wall -Wextra -Wpedantic
# `make run` calls mmgen; a shell where the venv is not activated has none on PATH,
# so the repository's own .venv (README, "Start here") is tried before giving up.
MMGEN ?= $(or $(shell command -v mmgen 2>/dev/null),$(wildcard $(abspath ../.venv/bin/mmgen)),mmgen)
PARAMS ?= $(BUILD_DIR)/paper.txt
AR ?= ar
PERIOD ?= 0.01
LIMIT ?= inf

# The solver's name is its folder's name; its macros are the name in upper case.
SOLVER := $(notdir $(abspath $(SOLVER_DIR)))
SOLVER_MACROS := $(shell echo '$(SOLVER)' | tr '[:lower:]' '[:upper:]')
SOURCES := $(sort $(wildcard $(SOLVER_DIR)/*.c))
HEADERS := $(wildcard $(SOLVER_DIR)/*.h)
ifeq ($(strip $(SOURCES)),)
$(error no generated C sources in $(SOLVER_DIR): run 'mmgen --links 3 --robots 4 --no-compile' in the repository root, or set SOLVER_DIR to a folder mmgen wrote)
endif

OBJECTS := $(patsubst $(SOLVER_DIR)/%.c,$(BUILD_DIR)/static/%.o,$(SOURCES))
PIC_OBJECTS := $(patsubst $(SOLVER_DIR)/%.c,$(BUILD_DIR)/shared/%.o,$(SOURCES))
STATIC_LIBRARY := $(BUILD_DIR)/lib$(SOLVER).a
SHARED_LIBRARY := $(BUILD_DIR)/lib$(SOLVER).so
EXAMPLE_FLAGS := -I$(SOLVER_DIR) -DSOLVER=$(SOLVER) -DSOLVER_MACROS=$(SOLVER_MACROS)

.PHONY: all run run-sampled clean

all: $(STATIC_LIBRARY) $(SHARED_LIBRARY) $(BUILD_DIR)/closed_loop $(BUILD_DIR)/closed_loop_shared \
	$(BUILD_DIR)/sampled_loop

$(BUILD_DIR)/static/%.o: $(SOLVER_DIR)/%.c $(HEADERS)
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS) $(CFLAGS) -c $< -o $@

$(BUILD_DIR)/shared/%.o: $(SOLVER_DIR)/%.c $(HEADERS)
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS) $(CFLAGS) -fPIC -c $< -o $@

$(STATIC_LIBRARY): $(OBJECTS)
	@rm -f $@
	$(AR) rcs $@ $^

$(SHARED_LIBRARY): $(PIC_OBJECTS)
	$(CC) $(CFLAGS) $(LDFLAGS) -shared -o $@ $^ -lm

$(BUILD_DIR)/closed_loop: closed_loop.c params_reader.h $(STATIC_LIBRARY) $(HEADERS)
	$(CC) $(CPPFLAGS) $(CFLAGS) $(EXAMPLE_FLAGS) closed_loop.c $(STATIC_LIBRARY) $(LDFLAGS) -lm -o $@

$(BUILD_DIR)/sampled_loop: sampled_loop.c params_reader.h $(STATIC_LIBRARY) $(HEADERS)
	$(CC) $(CPPFLAGS) $(CFLAGS) $(EXAMPLE_FLAGS) sampled_loop.c $(STATIC_LIBRARY) $(LDFLAGS) -lm -o $@

# rpath: the example finds the shared library where it was built.
$(BUILD_DIR)/closed_loop_shared: closed_loop.c params_reader.h $(SHARED_LIBRARY) $(HEADERS)
	$(CC) $(CPPFLAGS) $(CFLAGS) $(EXAMPLE_FLAGS) closed_loop.c -L$(BUILD_DIR) -l$(SOLVER) \
		-Wl,-rpath,$(abspath $(BUILD_DIR)) $(LDFLAGS) -lm -o $@

$(BUILD_DIR)/paper.txt:
	@command -v $(firstword $(MMGEN)) >/dev/null 2>&1 || { echo "examples/Makefile: no mmgen command ($(MMGEN)): activate the venv (. .venv/bin/activate) or run make run MMGEN=/path/to/mmgen" >&2; exit 2; }
	@mkdir -p $(dir $@)
	$(MMGEN) export-params -o $@

run: $(BUILD_DIR)/closed_loop $(PARAMS)
	$(BUILD_DIR)/closed_loop $(PARAMS)

run-sampled: $(BUILD_DIR)/sampled_loop $(PARAMS)
	$(BUILD_DIR)/sampled_loop $(PARAMS) control_period=$(PERIOD) accel_limit=$(LIMIT)

clean:
	rm -f $(OBJECTS) $(PIC_OBJECTS) $(STATIC_LIBRARY) $(SHARED_LIBRARY) \
		$(BUILD_DIR)/closed_loop $(BUILD_DIR)/closed_loop_shared $(BUILD_DIR)/sampled_loop $(BUILD_DIR)/paper.txt
	rmdir $(BUILD_DIR)/static $(BUILD_DIR)/shared $(BUILD_DIR) 2>/dev/null || true
