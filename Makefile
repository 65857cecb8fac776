# The two commands a fresh Debian 12 machine needs: `make demo` and `make test`.
BUILD ?= build
JOBS ?= $(shell nproc)
CMAKE_FLAGS ?=

# The programs the demo runs; `make demo` builds only these, `make test` builds the rest.
DEMO_TARGETS = emotion-server emotion-agent emotion-client emotionctl emotion-web

# CI's further runs (.ci/run; docs/development.md): the tests again
# under AddressSanitizer and UBSan (with clang's lock analysis and the fuzzers in the same tree),
# and the concurrency tests under ThreadSanitizer.
ASAN_BUILD ?= build-asan
TSAN_BUILD ?= build-tsan
FUZZ_SECONDS ?= 20
CLANG = -G Ninja -DCMAKE_CXX_COMPILER=clang++ -DEMOTION_BUILD_TESTS=ON -DEMOTION_BUILD_BENCH=OFF
TSAN_TARGETS = server_tests agent_server_tests client_remote_tests web_tests
TSAN_TESTS = $(shell cat tests/sanitizers/tsan-tests.txt | grep -v '^\#' | paste -sd'|')

.PHONY: deps deps-ci configure build demo-build demo test package asan tsan fuzz format format-check tidy-check asan-configure clean

deps:
	@deploy/install-deps.sh

deps-ci:
	@deploy/install-deps.sh --ci

configure: deps
	@cmake -S . -B $(BUILD) -G Ninja -DEMOTION_BUILD_TESTS=ON $(CMAKE_FLAGS) >/dev/null

build: configure
	@cmake --build $(BUILD) -j $(JOBS)

demo-build: configure
	@cmake --build $(BUILD) -j $(JOBS) --target $(DEMO_TARGETS)

demo: demo-build
	@deploy/demo.sh $(BUILD)

test: build
	@cd $(BUILD) && ctest -j $(JOBS) --output-on-failure --timeout 600

# The Debian packages (deploy/debian/packaging.cmake), into $(BUILD)/packages/.
package: build
	@cd $(BUILD) && cpack -G DEB -B packages >/dev/null && ls packages/*.deb

asan: deps-ci
	@cmake -S . -B $(ASAN_BUILD) $(CLANG) -DEMOTION_SANITIZE=address,undefined -DEMOTION_FUZZ=ON >/dev/null
	@cmake --build $(ASAN_BUILD) -j $(JOBS)
	@cd $(ASAN_BUILD) && ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 \
	  LSAN_OPTIONS=suppressions=$(CURDIR)/tests/sanitizers/lsan.supp \
	  UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
	  ctest -j $(JOBS) --output-on-failure --timeout 900 --repeat until-pass:2

fuzz: asan
	@tests/fuzz/run.sh $(ASAN_BUILD) $(FUZZ_SECONDS)

tsan: deps-ci
	@cmake -S . -B $(TSAN_BUILD) $(CLANG) -DEMOTION_SANITIZE=thread >/dev/null
	@cmake --build $(TSAN_BUILD) -j $(JOBS) --target $(TSAN_TARGETS)
	@cd $(TSAN_BUILD) && TSAN_OPTIONS=halt_on_error=1:second_deadlock_stack=1:suppressions=$(CURDIR)/tests/sanitizers/tsan.supp \
	  ctest -j $(JOBS) --output-on-failure --timeout 900 -R '$(TSAN_TESTS)'

# The C++ files git tracks, in .clang-format's format (docs/development.md). format-check is CI's
# first step: it changes nothing and fails naming every line out of format; format rewrites them.
FORMAT_FILES = git ls-files -z '*.cpp' '*.h' ':!:tests/data/*'
format-check: deps-ci
	@$(FORMAT_FILES) | xargs -0 clang-format-14 --dry-run --Werror -style=file
	@echo "format-check: every C++ file is in .clang-format's format"
format: deps-ci
	@$(FORMAT_FILES) | xargs -0 clang-format-14 -i -style=file

# clang-tidy (.clang-tidy) over the C++ files changed since .ci/tidy-base, with the sanitizer
# tree's compile commands (clang's, fuzzers included); CI runs it after `make fuzz` has built that
# tree (docs/development.md, "Lint").
tidy-check: deps-ci
	@test -f $(ASAN_BUILD)/compile_commands.json || $(MAKE) --no-print-directory asan-configure
	@.ci/tidy-changed $(ASAN_BUILD)
asan-configure:
	@cmake -S . -B $(ASAN_BUILD) $(CLANG) -DEMOTION_SANITIZE=address,undefined -DEMOTION_FUZZ=ON >/dev/null
	@cmake --build $(ASAN_BUILD) -j $(JOBS) --target emotion_proto

clean:
	rm -rf $(BUILD) $(ASAN_BUILD) $(TSAN_BUILD)
