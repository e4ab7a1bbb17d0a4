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
# The C API's example hosts and install check: Vulkan's headers, pkg-config, CMake.
CAPI_PACKAGES := libvulkan-dev pkg-config cmake
TEST_PACKAGES := vulkan-validationlayers xvfb $(VIEW_PACKAGES) $(MPI_PACKAGES) $(CAPI_PACKAGES)

.PHONY: demo test deps test-deps bench check embedder-deps capi install install-check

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
# ISOCAST_CAPI_LIB: tests/capi.rs compiles and runs the C example hosts against the
# library `make capi` built.
test: test-deps embedder-deps capi install-check
	ISOCAST_VALIDATION=1 ISOCAST_VIEW_TEST=required ISOCAST_MPI_TEST=required ISOCAST_CAPI_LIB=$(CARGO_TARGET_DIR)/release $(CARGO) test --release --all-targets --features mpi,capi -- --test-threads=2
	ISOCAST_VALIDATION=1 $(CARGO) test --release --doc --features mpi,capi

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

# The C API as C hosts link it: libisocast.so and libisocast.a (no default features:
# rendering and loading only), the header include/isocast.h, and the system libraries a
# static link needs (rustc's native-static-libs, kept for the pkg-config file).
RELEASE := $(CARGO_TARGET_DIR)/release
VERSION := $(shell sed -n 's/^version = "\(.*\)"/\1/p' Cargo.toml | head -1)
capi: deps
	$(CARGO) rustc --release --lib --no-default-features --features capi --crate-type cdylib,staticlib -- --print native-static-libs 2> $(RELEASE)/capi-build.log || { cat $(RELEASE)/capi-build.log; exit 1; }
	@sed -n 's/.*native-static-libs: //p' $(RELEASE)/capi-build.log | tail -1 > $(RELEASE)/isocast-static-libs.txt
	@echo "capi: $(RELEASE)/libisocast.so, libisocast.a; static link also needs: $$(cat $(RELEASE)/isocast-static-libs.txt)"

# `make install PREFIX=...`: header, shared and static library, pkg-config file and CMake
# package config (find_package(isocast)).
PREFIX ?= /usr/local
install: capi
	install -d $(DESTDIR)$(PREFIX)/include $(DESTDIR)$(PREFIX)/lib/pkgconfig $(DESTDIR)$(PREFIX)/lib/cmake/isocast
	install -m 644 include/isocast.h $(DESTDIR)$(PREFIX)/include/isocast.h
	install -m 755 $(RELEASE)/libisocast.so $(DESTDIR)$(PREFIX)/lib/libisocast.so
	install -m 644 $(RELEASE)/libisocast.a $(DESTDIR)$(PREFIX)/lib/libisocast.a
	printf '%s\n' 'prefix=$(PREFIX)' 'libdir=$${prefix}/lib' 'includedir=$${prefix}/include' '' \
	  'Name: isocast' 'Description: Isosurface ray casting of 3D volumes in Vulkan compute shaders' \
	  'Version: $(VERSION)' 'Requires: vulkan' 'Libs: -L$${libdir} -lisocast' \
	  "Libs.private: $$(cat $(RELEASE)/isocast-static-libs.txt)" 'Cflags: -I$${includedir}' \
	  > $(DESTDIR)$(PREFIX)/lib/pkgconfig/isocast.pc
	printf '%s\n' '# isocast, installed by its Makefile: the imported target isocast::isocast.' \
	  'get_filename_component(_isocast_prefix "$${CMAKE_CURRENT_LIST_DIR}/../../.." ABSOLUTE)' \
	  'find_package(Vulkan REQUIRED)' \
	  'if(NOT TARGET isocast::isocast)' \
	  '  add_library(isocast::isocast SHARED IMPORTED)' \
	  '  set_target_properties(isocast::isocast PROPERTIES' \
	  '    IMPORTED_LOCATION "$${_isocast_prefix}/lib/libisocast.so"' \
	  '    INTERFACE_INCLUDE_DIRECTORIES "$${_isocast_prefix}/include"' \
	  '    INTERFACE_LINK_LIBRARIES Vulkan::Headers)' \
	  'endif()' > $(DESTDIR)$(PREFIX)/lib/cmake/isocast/isocastConfig.cmake
	printf '%s\n' 'set(PACKAGE_VERSION "$(VERSION)")' \
	  'if(PACKAGE_FIND_VERSION VERSION_GREATER PACKAGE_VERSION)' '  set(PACKAGE_VERSION_COMPATIBLE FALSE)' \
	  'else()' '  set(PACKAGE_VERSION_COMPATIBLE TRUE)' 'endif()' \
	  > $(DESTDIR)$(PREFIX)/lib/cmake/isocast/isocastConfigVersion.cmake
	@echo "installed isocast $(VERSION) under $(DESTDIR)$(PREFIX)"

# Installs into a fresh prefix and builds the C example there both ways a C project
# would: pkg-config (shared and static) and CMake; runs the pkg-config build.
install-check: test-deps
	@prefix=$$(mktemp -d) && build=$$(mktemp -d) && \
	$(MAKE) --no-print-directory install PREFIX=$$prefix && \
	export PKG_CONFIG_PATH=$$prefix/lib/pkgconfig && \
	cc -std=c11 -Wall -Werror -o $$build/render-pc examples/c/render.c $$(pkg-config --cflags --libs isocast) -lm -Wl,-rpath,$$prefix/lib && \
	cc -std=c11 -Wall -Werror -o $$build/render-static examples/c/render.c $$(pkg-config --cflags isocast) $$prefix/lib/libisocast.a $$(pkg-config --static --libs-only-other --libs-only-l isocast | sed 's/-lisocast//') -lm && \
	cmake -S examples/c -B $$build/cmake -DCMAKE_PREFIX_PATH=$$prefix -DCMAKE_BUILD_TYPE=Release > $$build/cmake.log && \
	cmake --build $$build/cmake >> $$build/cmake.log && \
	head -c 4096 /dev/zero | tr '\0' '\310' > $$build/cube_16x16x16_uint8.raw && \
	$$build/render-static $$build/cube_16x16x16_uint8.raw 16 16 $$build/s.rgba $$build/s.depth > /dev/null && \
	$$build/cmake/render $$build/cube_16x16x16_uint8.raw 16 16 $$build/c.rgba $$build/c.depth > /dev/null && \
	$$build/render-pc $$build/cube_16x16x16_uint8.raw 16 16 $$build/p.rgba $$build/p.depth && \
	cmp $$build/p.rgba $$build/s.rgba && cmp $$build/p.rgba $$build/c.rgba && \
	echo "install-check: pkg-config (shared, static) and CMake builds against $$prefix agree" && \
	rm -rf $$prefix $$build
