# The two commands: `make run` and `make test` (see README.md).
BUILD ?= build
JOBS ?= 2
CMAKE_FLAGS ?= -DCMAKE_BUILD_TYPE=Release
ARGS ?=

.PHONY: run test configure build deps test-deps clean

run: deps configure
	cmake --build $(BUILD) --target semnav-server -j$(JOBS)
	./$(BUILD)/server/semnav-server $(ARGS)

test: test-deps build
	ctest --test-dir $(BUILD) --output-on-failure -j$(JOBS)

configure:
	cmake -S . -B $(BUILD) $(CMAKE_FLAGS)

build: configure
	cmake --build $(BUILD) -j$(JOBS)

deps:
	scripts/install_deps.sh

test-deps:
	scripts/install_deps.sh --test

clean:
	rm -rf $(BUILD)
