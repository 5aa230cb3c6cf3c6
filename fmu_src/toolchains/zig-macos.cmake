# Cross build for macOS with zig's C compiler (the `ziglang` wheel on PyPI: zig carries the macOS
# libc headers and the libSystem stubs, so no SDK is needed). Included by x86_64-darwin.cmake and
# aarch64-darwin.cmake, which set NTSMC_ZIG_TARGET; used by cross.cmake's cross builds, and by hand:
#   cmake -S fmu_src -B build-mac -DCMAKE_TOOLCHAIN_FILE=fmu_src/toolchains/aarch64-darwin.cmake \
#     -DNTSMC_FMU_BINARIES_ONLY=ON -DNTSMC_ZIG="$(python -c 'import ziglang, os; print(os.path.dirname(ziglang.__file__))')/zig"
#
# zig is one program with subcommands (zig cc, zig ar, zig ranlib), and CMake wants one program per
# tool, so this file writes three small wrapper scripts beside the build tree, each with the target
# and the zig cache directory (NTSMC_ZIG_CACHE, default <build>/zig-cache: zig compiles the
# libSystem stubs and compiler-rt for each target once, about 5 s of CPU, and reuses them).
set(CMAKE_SYSTEM_NAME Darwin)
if(NTSMC_ZIG_TARGET MATCHES "^aarch64")
  set(CMAKE_SYSTEM_PROCESSOR arm64)
else()
  set(CMAKE_SYSTEM_PROCESSOR x86_64)
endif()
# a try_compile project (CheckIPOSupported's) takes the compiler the main project found; the main
# project writes the wrappers at every configure, so that a new zig (a new .venv) replaces the old
get_property(_ntsmc_in_try_compile GLOBAL PROPERTY IN_TRY_COMPILE)
if(NOT _ntsmc_in_try_compile)
  if(NOT NTSMC_ZIG)
    find_program(NTSMC_ZIG NAMES zig REQUIRED)
  endif()
  if(NOT NTSMC_ZIG_CACHE)
    set(NTSMC_ZIG_CACHE "${CMAKE_BINARY_DIR}/zig-cache")
  endif()
  set(_ntsmc_wrap "${CMAKE_BINARY_DIR}/zig-${NTSMC_ZIG_TARGET}")
  foreach(_tool "cc -target ${NTSMC_ZIG_TARGET}" ar ranlib)
    string(REGEX REPLACE " .*" "" _name "${_tool}")
    file(WRITE "${_ntsmc_wrap}.tmp/${_name}"
      "#!/bin/sh\n# zig ${_tool} (written by fmu_src/toolchains/zig-macos.cmake)\n"
      "ZIG_GLOBAL_CACHE_DIR='${NTSMC_ZIG_CACHE}' ZIG_LOCAL_CACHE_DIR='${NTSMC_ZIG_CACHE}'\n"
      "export ZIG_GLOBAL_CACHE_DIR ZIG_LOCAL_CACHE_DIR\n"
      "exec '${NTSMC_ZIG}' ${_tool} \"$@\"\n")
    file(COPY "${_ntsmc_wrap}.tmp/${_name}" DESTINATION "${_ntsmc_wrap}"
      FILE_PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ GROUP_EXECUTE WORLD_READ WORLD_EXECUTE)
  endforeach()
  file(REMOVE_RECURSE "${_ntsmc_wrap}.tmp")
  set(CMAKE_C_COMPILER "${_ntsmc_wrap}/cc")
  set(CMAKE_AR "${_ntsmc_wrap}/ar" CACHE FILEPATH "zig ar")
  set(CMAKE_RANLIB "${_ntsmc_wrap}/ranlib" CACHE FILEPATH "zig ranlib")
endif()
# zig's -target names the macOS version (the binaries' LC_BUILD_VERSION minos): no CMake -arch,
# -isysroot or -mmacosx-version-min flags on top, and no host library (libm is part of libSystem)
set(CMAKE_OSX_ARCHITECTURES "" CACHE STRING "" FORCE)
set(CMAKE_OSX_DEPLOYMENT_TARGET "" CACHE STRING "" FORCE)
set(CMAKE_OSX_SYSROOT "" CACHE STRING "" FORCE)
set(CMAKE_FIND_ROOT_PATH "${CMAKE_CURRENT_LIST_DIR}/no-macos-sysroot")
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
