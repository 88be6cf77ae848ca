# The two README commands: `make demo` and `make test`. Each installs missing Debian packages first.
BUILD ?= build
ASAN_BUILD ?= build-asan
FUZZ_BUILD ?= build-fuzz
FUZZ_SECONDS ?= 60
FUZZ_TARGETS ?=
FUZZ_PIPELINE ?= ON
JOBS ?= $(shell nproc)
CMAKE_FLAGS ?=

.PHONY: all deps configure build test test-sanitize fuzz demo bench format clean

all: build

deps:
	@bash scripts/install-deps.sh

$(BUILD)/CMakeCache.txt: | deps
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release $(CMAKE_FLAGS)

configure: $(BUILD)/CMakeCache.txt

build: deps configure
	cmake --build $(BUILD) -j $(JOBS)

test: build
	ctest --test-dir $(BUILD) --output-on-failure -j $(JOBS)

# Unit tests under AddressSanitizer + UndefinedBehaviorSanitizer (CI runs this too); the end-to-end
# CLI tests run in `make test` only, so the command line is not built here. -O1 with line tables and
# assertions on: enough for readable reports, and the build stays short for CI.
test-sanitize: deps
	cmake -S . -B $(ASAN_BUILD) -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1" \
	  -DSEGCAT_SANITIZE=ON -DSEGCAT_BUILD_BENCH=OFF -DSEGCAT_BUILD_APPS=OFF
	cmake --build $(ASAN_BUILD) -j $(JOBS)
	ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 \
	  ctest --test-dir $(ASAN_BUILD) --output-on-failure -j $(JOBS) -LE 'slow|cli'

# libFuzzer targets for every parser (fuzz/), FUZZ_SECONDS each, under ASan + UBSan: a build of its
# own with clang (every module but eval: the config target needs every stage's Params; apps, tests
# and benchmarks are not built). FUZZ_TARGETS="pcd config" runs a subset. FUZZ_PIPELINE=OFF builds
# only the eight targets that need no pipeline module (not config, frames_jsonl): CI's fuzz pass
# (.ci/run, docs/reliability.md "Fuzzing") runs `make fuzz FUZZ_PIPELINE=OFF FUZZ_SECONDS=10` in
# build-fuzz-ci/, time-boxed.
fuzz:
	@bash scripts/install-deps.sh fuzz
	cmake -S fuzz -B $(FUZZ_BUILD) -DCMAKE_CXX_COMPILER=clang++-14 -DSEGCAT_FUZZ_PIPELINE=$(FUZZ_PIPELINE)
	cmake --build $(FUZZ_BUILD) -j $(JOBS)
	bash fuzz/run.sh $(FUZZ_BUILD) $(FUZZ_SECONDS) ../shared/data $(FUZZ_TARGETS)

demo: build
	bash scripts/demo.sh $(BUILD)/bin/segcat out/demo

bench: build
	bash scripts/bench.sh $(BUILD)

format:
	clang-format -i $$(git ls-files '*.cpp' '*.hpp')

clean:
	rm -rf $(BUILD) $(ASAN_BUILD) $(FUZZ_BUILD) build-fuzz-ci
