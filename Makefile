# The two commands of the README. Both install what is missing (scripts/setup.sh), configure and
# build in build/ (Release), then run.
BUILD ?= build
JOBS ?= $(shell nproc)

.PHONY: setup build test bench clean

setup:
	@./scripts/setup.sh

build: setup
	@cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release -DUNTANGLE_WERROR=ON >/dev/null
	@cmake --build $(BUILD) -j $(JOBS)

# The whole test suite (what .ci/run runs).
test: build
	@ctest --test-dir $(BUILD) --output-on-failure -j $(JOBS)

# The benchmarks, as bench/README.md reports them.
bench: build
	@$(BUILD)/bench/sampling_bench --benchmark_min_time=0.5

clean:
	@rm -rf $(BUILD)
