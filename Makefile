# hexmesh developer entry points. `make test` is what CI runs (.ci/run).
BUILD_DIR ?= build
BUILD_TYPE ?= Release
JOBS ?= 2
CMAKE_FLAGS ?=

.PHONY: all deps build test demo bench clean

all: build

deps:
	scripts/install-deps.sh

build:
	cmake -S . -B $(BUILD_DIR) -DCMAKE_BUILD_TYPE=$(BUILD_TYPE) $(CMAKE_FLAGS)
	cmake --build $(BUILD_DIR) -j$(JOBS)

test: deps build
	ctest --test-dir $(BUILD_DIR) --output-on-failure

demo: deps build
	mkdir -p $(BUILD_DIR)/demo
	$(BUILD_DIR)/client/hexmesh mesh examples/ecore.json --local \
	  -o $(BUILD_DIR)/demo/ecore.msh -o $(BUILD_DIR)/demo/ecore.vtu -o $(BUILD_DIR)/demo/ecore.inp \
	  --stats-json $(BUILD_DIR)/demo/ecore.stats.json

bench: build
	@if [ -x bench/run.sh ]; then bench/run.sh; \
	elif [ -f bench/run.sh ]; then bash bench/run.sh; \
	else echo "bench/run.sh not present"; fi

clean:
	rm -rf $(BUILD_DIR)
