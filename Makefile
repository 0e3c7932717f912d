# sdfkit: the two README commands and a few helpers.
BUILD ?= build
JOBS ?= $(shell nproc)
SDFKIT = $(BUILD)/apps/sdfkit

.PHONY: all deps configure build test demo bench clean

all: build

deps:
	./scripts/install-deps.sh

configure: deps
	@if [ ! -f $(BUILD)/build.ninja ]; then cmake -S . -B $(BUILD) -G Ninja -DCMAKE_BUILD_TYPE=Release; fi

build: configure
	cmake --build $(BUILD) -j $(JOBS)

test: build
	cd $(BUILD) && ctest --output-on-failure -j $(JOBS)

demo: build
	./scripts/demo.sh $(SDFKIT)

bench: build
	./scripts/bench.sh $(SDFKIT)

clean:
	rm -rf $(BUILD) out
