# The wheel's native build, driven by scikit-build-core (pyproject.toml): fmu_src/ built as
# ntsmc.build builds it in a checkout (the shared core library, the FMUs with the cross platforms'
# binaries where their toolchains are installed), then installed inside the package:
#   ntsmc/_prebuilt/   libntsmc_core.so (.dylib, .dll), fmus/*.fmu, ntsmc-platforms.json
#   ntsmc/_fmu_src/    the sources, to rebuild from (python -m ntsmc.build --force)
#   ntsmc/_records/benchmarks/   the committed benchmark records (benchmarks/results/*.json)
# An installed ntsmc loads these and never builds at first use (ntsmc.build.prebuilt).
cmake_minimum_required(VERSION 3.16)
project(ntsmc_wheel VERSION ${SKBUILD_PROJECT_VERSION} LANGUAGES NONE)

# The editable install of a checkout (`./run`: pip install -e) builds nothing here: ntsmc.build builds
# fmu_src/ into build/ on demand. It installs one .pth line, the checkout's root, appended to sys.path as
# a plain directory: a tree put first on PYTHONPATH (mutation testing's copies, the benchmarks' baselines)
# is then imported instead, which a redirecting import hook would not allow (pyproject.toml's override
# gives the editable wheel no packages of its own). ntsmc/__init__.py maps ntsmc.verification to
# verification/ in a checkout.
if(SKBUILD_STATE STREQUAL "editable")
  file(WRITE ${CMAKE_BINARY_DIR}/ntsmc_checkout.pth "${CMAKE_CURRENT_SOURCE_DIR}\n")
  install(FILES ${CMAKE_BINARY_DIR}/ntsmc_checkout.pth DESTINATION .)
  return()
endif()

# the FMUs carry the package's version (fmus.cmake)
set(NTSMC_FMU_VERSION "${SKBUILD_PROJECT_VERSION}" CACHE STRING "the version written into the FMUs")

# the cross platforms as ntsmc.build has them: NTSMC_CROSS = AUTO (default), ON or OFF, from the environment
# (or -C cmake.define.NTSMC_CROSS=...)
if(NOT DEFINED NTSMC_CROSS AND DEFINED ENV{NTSMC_CROSS})
  set(NTSMC_CROSS "$ENV{NTSMC_CROSS}" CACHE STRING "cross-build the FMU binaries for the other platforms: AUTO, ON or OFF")
endif()

# The macOS binaries are cross-built with zig's C compiler (fmu_src/cross.cmake), from the ziglang wheel
# that pyproject.toml's build requirements install into the build environment, where it is not on PATH.
if(NOT NTSMC_ZIG AND Python_EXECUTABLE AND NOT NTSMC_CROSS STREQUAL "OFF")
  execute_process(
    COMMAND "${Python_EXECUTABLE}" -c
      "import pathlib, ziglang; z = pathlib.Path(ziglang.__file__).parent / 'zig'; print(z if z.is_file() else '')"
    OUTPUT_VARIABLE _ntsmc_zig OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
  if(_ntsmc_zig)
    set(NTSMC_ZIG "${_ntsmc_zig}" CACHE FILEPATH "zig, whose C compiler cross-builds the macOS binaries")
  endif()
endif()

add_subdirectory(fmu_src)

set(_ntsmc_prebuilt ntsmc/_prebuilt)
install(TARGETS ntsmc_core LIBRARY DESTINATION ${_ntsmc_prebuilt} RUNTIME DESTINATION ${_ntsmc_prebuilt})
install(DIRECTORY ${NTSMC_FMU_DIR}/ DESTINATION ${_ntsmc_prebuilt}/fmus FILES_MATCHING PATTERN "*.fmu")
install(FILES ${NTSMC_OUT}/ntsmc-platforms.json DESTINATION ${_ntsmc_prebuilt})
# the committed benchmark records, which `ntsmc report` shows against their targets (ntsmc.build.BENCHMARK_RECORDS)
install(DIRECTORY benchmarks/results/ DESTINATION ntsmc/_records/benchmarks FILES_MATCHING PATTERN "*.json")
install(DIRECTORY fmu_src/ DESTINATION ntsmc/_fmu_src PATTERN "__pycache__" EXCLUDE PATTERN ".*" EXCLUDE)
