# isocast: `make demo` renders the built-in volume to isocast.png; `make test` runs the suite.
# One cargo profile (release) serves demo, tests and benches. build.rs compiles the GLSL
# with shaderc: Debian's (installed below) where present, linked by .ci/cargo; otherwise
# shaderc is built from source once per profile (about 10 minutes on 2 cores).

CARGO_TARGET_DIR ?= $(HOME)/.cache/isocast/target
export CARGO_TARGET_DIR
CARGO ?= sh $(CURDIR)/.ci/cargo
SUDO := $(shell [ "$$(id -u)" = 0 ] || echo sudo)
RUN_PACKAGES := libvulkan1 mesa-vulkan-drivers
# libshaderc-dev glslang-dev spirv-tools: the system shaderc .ci/cargo links; cmake,
# python3, g++ and ninja build it from source where those are missing.
BUILD_PACKAGES := cmake python3 g++ ninja-build fonts-dejavu-core libshaderc-dev glslang-dev spirv-tools
# xvfb: tests/view.rs runs `isocast view` on a virtual X display; winit loads the X
# libraries below at run time (dlopen), which nothing else here pulls in.
VIEW_PACKAGES := libxkbcommon-x11-0 libxcursor1 libxi6 libxrandr2 libx11-xcb1
# The `mpi` feature (tests/distributed.rs under mpirun): Open MPI, and libclang for the
# bindings rsmpi generates against its headers.
MPI_PACKAGES := openmpi-bin libopenmpi-dev libclang-dev
TEST_PACKAGES := vulkan-validationlayers xvfb $(VIEW_PACKAGES) $(MPI_PACKAGES)

.PHONY: demo test deps test-deps bench check embedder-deps

# Installs the Debian packages that are missing (dpkg decides), nothing else.
define install_missing
	@missing=""; for p in $(1); do dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	if [ -n "$$missing" ]; then \
	  echo "installing:$$missing"; \
	  $(SUDO) apt-get update -qq && DEBIAN_FRONTEND=noninteractive $(SUDO) apt-get install -y -qq $$missing; \
	fi
endef

deps:
	$(call install_missing,$(RUN_PACKAGES) $(BUILD_PACKAGES))

test-deps: deps
	$(call install_missing,$(TEST_PACKAGES))

# An existing isocast.png is kept (isocast refuses to overwrite it); `make demo FORCE=1` replaces it.
demo: deps
	$(CARGO) build --release --bin isocast
	$(CARGO_TARGET_DIR)/release/isocast render --builtin bucky --out isocast.png $(if $(FORCE),--force,)

# Crates the embedder's library (`default-features = false`) must not pull in: the CLI's,
# the benchmark's and the viewer's window crates.
CLI_ONLY_CRATES := clap indicatif plotters ctrlc env_logger serde_json winit ash-window raw-window-handle

# ISOCAST_VIEW_TEST / ISOCAST_MPI_TEST=required: the viewer and MPI tests fail instead of
# skipping when Xvfb or mpirun cannot run.
test: test-deps embedder-deps
	ISOCAST_VALIDATION=1 ISOCAST_VIEW_TEST=required ISOCAST_MPI_TEST=required $(CARGO) test --release --all-targets --features mpi -- --test-threads=2
	ISOCAST_VALIDATION=1 $(CARGO) test --release --doc --features mpi

# The library as an embedder takes it: builds without default features (with the example
# embedders copy), and its normal dependency tree names none of the CLI/benchmark crates.
embedder-deps:
	$(CARGO) build --release --lib --example embed --no-default-features
	@tree=$$($(CARGO) tree --no-default-features -e normal --prefix none --format '{p}') || exit 1; \
	found=$$(printf '%s\n' "$$tree" | awk '{print $$1}' | sort -u | grep -Fx $(foreach c,$(CLI_ONLY_CRATES),-e $(c))); \
	if [ -n "$$found" ]; then \
	  echo "error: the library without default features depends on:" $$found; exit 1; \
	fi; \
	echo "embedder-deps: no default features, $$(printf '%s\n' "$$tree" | awk '{print $$1}' | sort -u | wc -l) crates, none of $(CLI_ONLY_CRATES)"

bench: deps
	$(CARGO) bench --bench bisections

check: test-deps
	$(CARGO) fmt --check
	$(CARGO) clippy --release --all-targets --all-features -- -D warnings
	$(CARGO) clippy --release --lib --no-default-features -- -D warnings
	RUSTDOCFLAGS="-D warnings" $(CARGO) doc --no-deps --release
