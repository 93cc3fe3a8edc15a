# lfd: the two commands a fresh machine needs are `make demo` and `make test`; both set
# up what is missing on their own.

SHELL := /bin/bash
.SHELLFLAGS := -euo pipefail -c

LFD_CACHE ?= $(HOME)/.cache/lfd
export LFD_CACHE
# One build directory per machine kind outside the checkout, shared by every clone, so
# that reruns do not rebuild from scratch. Keyed by the CPU model because the build
# targets its vector units.
CPU_KEY := $(shell (grep -m1 'model name' /proc/cpuinfo 2>/dev/null || uname -m) | sha256sum | cut -c1-12)
export CARGO_TARGET_DIR ?= $(LFD_CACHE)/target-$(CPU_KEY)
CARGO ?= cargo
VENV := .venv
PY := $(VENV)/bin/python

.PHONY: all setup build test bench demo fmt clippy reference

all: build

## setup: the Python environment (.venv, cached), tmux, and the shared build directory
setup:
	@scripts/setup-venv.sh
	@scripts/setup-tools.sh
	@mkdir -p "$(CARGO_TARGET_DIR)"
	@if [ -L target ] || [ ! -e target ]; then ln -sfn "$(CARGO_TARGET_DIR)" target; fi
	@# Clones share the build directory, and cargo reuses a crate built in another clone
	@# whose sources are no newer, with that clone's paths compiled in (fixtures, the
	@# shipped model). Our own crates are rebuilt when the checkout changes; their
	@# dependencies stay cached.
	@stamp="$(CARGO_TARGET_DIR)/.checkout"; \
	if [ "$$(cat "$$stamp" 2>/dev/null)" != "$(CURDIR)" ]; then \
		echo "setup: a new checkout: rebuilding lfd's own crates"; \
		$(CARGO) clean -q -p lfd -p lfd-registration -p lfd-robot -p lfd-demos -p lfd-appearance; \
		echo "$(CURDIR)" > "$$stamp"; \
	fi

build: setup
	$(CARGO) build --release -p lfd

## test: formatting, lints, every test, and the NumPy reference's fixtures
test: setup
	$(CARGO) fmt --all -- --check
	$(CARGO) clippy --workspace --all-targets -- -D warnings
	$(MAKE) --no-print-directory reference
	$(CARGO) test --workspace

## reference: the committed fixtures are what the committed NumPy script writes
reference: setup
	$(PY) python/reference/tps_reference.py selftest
	scripts/check-fixtures.sh $(PY)

## bench: criterion benchmarks, `lfd bench` (registration, robot, demos, appearance, record), the NumPy reference timing
bench: build
	$(CARGO) bench -p lfd-registration --bench registration
	"$(CARGO_TARGET_DIR)/release/lfd" bench registration
	"$(CARGO_TARGET_DIR)/release/lfd" bench robot
	"$(CARGO_TARGET_DIR)/release/lfd" bench demos
	"$(CARGO_TARGET_DIR)/release/lfd" bench appearance
	"$(CARGO_TARGET_DIR)/release/lfd" bench record
	$(PY) python/reference/tps_reference.py bench --points 60 150

## demo: the main job on the built-in default
demo: build
	"$(CARGO_TARGET_DIR)/release/lfd" demo

fmt:
	$(CARGO) fmt --all

clippy:
	$(CARGO) clippy --workspace --all-targets -- -D warnings
