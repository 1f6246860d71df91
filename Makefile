# pavecloud: `make demo` and `make test` do all the set-up on a fresh Debian 12 machine.
BUILD      ?= build
JOBS       ?= $(shell nproc)
CMAKE_ARGS ?=

# Debian packages the library, the command and the tests need (Open MPI: `pavecloud batch` over ranks).
DEPS       := cmake g++ make ninja-build libeigen3-dev libnanoflann-dev libcli11-dev nlohmann-json3-dev libtbb-dev \
              libgtest-dev libbenchmark-dev libgdal-dev libfmt-dev libopenmpi-dev openmpi-bin
# For `make test` only: headless Chromium loads the HTML report, and a PostgreSQL 15 + PostGIS 3 server
# that a test starts takes a batch's tables (each test skips, saying why, when its package cannot be
# installed).
TEST_DEPS  := chromium
DB_DEPS    := postgresql-15-postgis-3
# Extra packages for `make bench` (baselines) and `make fuzz` (libFuzzer).
BENCH_DEPS := $(DEPS) libopen3d-dev
FUZZ_DEPS  := $(DEPS) clang libclang-rt-14-dev

SUDO := $(shell [ "$$(id -u)" = 0 ] || echo sudo)

.PHONY: all deps build demo test bench fuzz fuzz-run format architecture clean

all: build

# Installs only the packages that are missing, non-interactively.
define install_missing
	@missing=""; for p in $(1); do \
	  dpkg-query -W -f='$${Status}\n' $$p 2>/dev/null | grep -q "install ok installed" || missing="$$missing $$p"; \
	done; \
	if [ -n "$$missing" ]; then \
	  echo "installing:$$missing"; \
	  $(SUDO) apt-get update -qq && \
	  DEBIAN_FRONTEND=noninteractive $(SUDO) apt-get install -y -qq --no-install-recommends $$missing; \
	fi
endef

deps:
	$(call install_missing,$(DEPS))

# Ninja keeps both cores busy across targets (make waits for a library before its users start).
GENERATOR  ?= Ninja

$(BUILD)/CMakeCache.txt: | deps
	cmake -S . -B $(BUILD) -G "$(GENERATOR)" -DCMAKE_BUILD_TYPE=Release $(CMAKE_ARGS)

build: deps $(BUILD)/CMakeCache.txt
	cmake --build $(BUILD) -j $(JOBS)

# Only the command the demo runs (the tests are built by `make test`).
demo: deps $(BUILD)/CMakeCache.txt
	cmake --build $(BUILD) -j $(JOBS) --target pavecloud-cli
	./$(BUILD)/pavecloud demo -o pavecloud-demo

test: build
	$(call install_missing,$(TEST_DEPS)) || echo "chromium could not be installed: the HTML report test will skip"
	$(call install_missing,$(DB_DEPS)) || echo "PostGIS could not be installed: the batch database test will skip"
	cd $(BUILD) && ctest --output-on-failure -j $(JOBS) --timeout 600

bench:
	$(call install_missing,$(BENCH_DEPS))
	cmake -S . -B $(BUILD)-bench -DCMAKE_BUILD_TYPE=Release -DPAVE_BUILD_TESTS=OFF -DPAVE_BUILD_BENCH=ON
	cmake --build $(BUILD)-bench -j $(JOBS)
	./$(BUILD)-bench/bench/pavecloud-bench
	./$(BUILD)-bench/bench/pavecloud-bench-stitch
	./$(BUILD)-bench/bench/pavecloud-bench-segment
	./$(BUILD)-bench/bench/pavecloud-bench-uav
	./$(BUILD)-bench/bench/pavecloud-bench-real

# Builds the libFuzzer targets; run one with e.g. `build-fuzz/fuzz/fuzz_ply -max_total_time=600 corpus/`.
fuzz:
	$(call install_missing,$(FUZZ_DEPS))
	CXX=clang++ cmake -S . -B $(BUILD)-fuzz -DCMAKE_BUILD_TYPE=RelWithDebInfo -DPAVE_BUILD_TESTS=OFF \
	  -DPAVE_BUILD_FUZZ=ON -DPAVE_WERROR=OFF
	cmake --build $(BUILD)-fuzz -j $(JOBS) --target fuzz_ply fuzz_las fuzz_pcd fuzz_xyz

# Each reader's fuzz target on its seed corpus (and what earlier runs kept) for FUZZ_SECONDS; a
# finding (a crash, a sanitizer report, a hang, an abort on a malformed cloud) fails it. CI runs it.
FUZZ_SECONDS ?= 60
fuzz-run: fuzz
	@for r in ply las pcd xyz; do \
	  mkdir -p $(BUILD)-fuzz/corpus/$$r && \
	  echo "fuzz_$$r: $(FUZZ_SECONDS) s" && \
	  ./$(BUILD)-fuzz/fuzz/fuzz_$$r -max_total_time=$(FUZZ_SECONDS) -rss_limit_mb=2048 -timeout=20 \
	    -print_final_stats=1 $(BUILD)-fuzz/corpus/$$r fuzz/seeds/$$r > $(BUILD)-fuzz/fuzz_$$r.log 2>&1 || \
	    { tail -40 $(BUILD)-fuzz/fuzz_$$r.log; exit 1; }; \
	  grep -E "^stat::(number_of_executed_units|new_units_added)" $(BUILD)-fuzz/fuzz_$$r.log; \
	done

format:
	clang-format -i $$(git ls-files '*.cpp' '*.hpp')

# The module picture in docs/architecture.md, written anew from the includes (and the layer check).
architecture:
	cmake -DSOURCE=$(CURDIR) -DDOC=docs/architecture.md -DWRITE=ON -P cmake/check_layers.cmake

clean:
	rm -rf $(BUILD) $(BUILD)-bench $(BUILD)-fuzz
