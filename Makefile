# sdfkit: the two README commands and a few helpers.
BUILD ?= build
JOBS ?= $(shell nproc)
SDFKIT = $(BUILD)/apps/sdfkit
PREFIX ?= /usr/local
# Debian packages are installed once per build tree (and again when the list changes);
# `make deps` always checks.
DEPS_STAMP = $(BUILD)/.deps-installed

.PHONY: all deps configure build test demo bench install python clean fuzz sanitize

all: build

deps:
	./scripts/install-deps.sh
	@mkdir -p $(BUILD) && touch $(DEPS_STAMP)

$(DEPS_STAMP): scripts/install-deps.sh
	./scripts/install-deps.sh
	@mkdir -p $(BUILD) && touch $(DEPS_STAMP)

configure: $(DEPS_STAMP)
	@if [ ! -f $(BUILD)/build.ninja ]; then cmake -S . -B $(BUILD) -G Ninja -DCMAKE_BUILD_TYPE=Release; fi

build: configure
	cmake --build $(BUILD) -j $(JOBS)

test: build
	cd $(BUILD) && ctest --output-on-failure -j $(JOBS)

demo: build
	./scripts/demo.sh $(SDFKIT)

bench: build
	./scripts/bench.sh $(SDFKIT)

# The Python module into build/python: PYTHONPATH=build/python /usr/bin/python3 -c "import sdfkit"
python: configure
	cmake --build $(BUILD) -j $(JOBS) --target _sdfkit
	@echo "use it with: PYTHONPATH=$(BUILD)/python /usr/bin/python3"

# libFuzzer targets (clang-14, build-fuzz), FUZZ_SECONDS (default 60) each; docs/testing.md.
fuzz: build
	./scripts/install-deps.sh fuzz
	JOBS=$(JOBS) ./scripts/fuzz.sh $(SDFKIT)

# The suite under ASan+UBSan (build-asan), the parallel parts under TSan (build-tsan).
sanitize: $(DEPS_STAMP)
	JOBS=$(JOBS) ./scripts/sanitize.sh

install: build
	cmake --install $(BUILD) --prefix $(PREFIX)

clean:
	rm -rf $(BUILD) out build-asan build-tsan build-fuzz
