# The two commands of the README. Both install what is missing (scripts/setup.sh), configure and
# build in build/ (Release), then run.
BUILD ?= build
JOBS ?= $(shell nproc)

.PHONY: setup setup-tests build demo test bench fuzz models clean

setup:
	@./scripts/setup.sh

build: setup
	@cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release -DUNTANGLE_WERROR=ON >/dev/null
	@cmake --build $(BUILD) -j $(JOBS)

# The main job: the built-in humanoid's scenarios written and solved into out/ (files and reports).
demo: build
	@$(BUILD)/cli/untangle demo --out out --docs docs

# The whole test suite (what .ci/run runs).
test: setup-tests build
	@ctest --test-dir $(BUILD) --output-on-failure -j $(JOBS)

# What only the tests need (Blender, for the add-on's test), before the build looks for it.
setup-tests:
	@./scripts/setup.sh --tests

# The benchmarks, as bench/README.md reports them.
bench: build
	@$(BUILD)/bench/sampling_bench --benchmark_min_time=0.5
	@bench/run_detection.sh $(BUILD)
	@$(BUILD)/bench/planner_bench --benchmark_min_time=0.5 --benchmark_repetitions=3 --benchmark_report_aggregates_only=true
	@$(BUILD)/bench/repair_bench --benchmark_min_time=0.05
	@$(BUILD)/bench/batch_bench
	@if [ -x $(BUILD)/bench/ompl_bench ]; then $(BUILD)/bench/ompl_bench; else echo "ompl_bench not built (UNTANGLE_WITH_PEERS=1 make setup installs libompl-dev)"; fi

# The committed humanoid files (tests check that they are what this writes).
models: build
	@$(BUILD)/cli/untangle humanoid --resolution 34 -o models/humanoid.glb
	@$(BUILD)/cli/untangle humanoid --resolution 34 --skinned -o models/humanoid-skinned.glb
	@$(BUILD)/cli/untangle humanoid --resolution 34 --scenarios -o models/humanoid-scenarios.glb

# The loader fuzzer: clang with ASan + UBSan, seeded from ../shared/models, FUZZ_SECONDS long.
FUZZ_SECONDS ?= 600
FUZZ_MAX_LEN ?= 65536
fuzz: setup
	@cmake -S . -B build-fuzz -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=clang++ \
	  -DUNTANGLE_BUILD_FUZZ=ON -DUNTANGLE_SANITIZE=ON -DUNTANGLE_TINYGLTF_FROM_HEADER=ON \
	  -DUNTANGLE_BUILD_TESTS=OFF -DUNTANGLE_BUILD_BENCH=OFF >/dev/null
	@cmake --build build-fuzz -j $(JOBS) --target gltf_load_fuzzer
	@mkdir -p build-fuzz/corpus && find ../shared/models models -name '*.gl*' -exec cp {} build-fuzz/corpus/ \;
	@cd build-fuzz && ./fuzz/gltf_load_fuzzer -max_total_time=$(FUZZ_SECONDS) -max_len=$(FUZZ_MAX_LEN) \
	  -rss_limit_mb=4096 -timeout=20 -print_final_stats=1 corpus 2>&1 | \
	  grep -E "^#[0-9]+ +(INITED|DONE)|^Done|ERROR|SUMMARY|stat::number_of_executed_units|artifact"

clean:
	@rm -rf $(BUILD)
