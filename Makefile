# The two commands a fresh Debian 12 machine needs: `make demo` and `make test`.
BUILD ?= build
JOBS ?= $(shell nproc)
CMAKE_FLAGS ?=

.PHONY: deps configure build demo test clean

deps:
	@deploy/install-deps.sh

configure: deps
	@cmake -S . -B $(BUILD) -G Ninja -DEMOTION_BUILD_TESTS=ON $(CMAKE_FLAGS) >/dev/null

build: configure
	@cmake --build $(BUILD) -j $(JOBS)

demo: build
	@deploy/demo.sh $(BUILD)

test: build
	@cd $(BUILD) && ctest -j $(JOBS) --output-on-failure --timeout 600

clean:
	rm -rf $(BUILD)
