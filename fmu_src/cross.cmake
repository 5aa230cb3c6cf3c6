# Cross builds of the FMU binaries (and of the C test drivers in tests/) for the
# platforms other than the host's, each an ExternalProject that configures this
# same source tree with a toolchain file from toolchains/ and
# NTSMC_FMU_BINARIES_ONLY: the same sources, the same warnings-as-errors flags,
# the same export rules. fmus.cmake packs their binaries next to the host's.
#
#   NTSMC_CROSS = AUTO  build a platform when its cross compiler is installed, and
#                       say which were skipped and why (default)
#                 ON    a missing cross compiler is a configure error
#                 OFF   host binaries only
#
# Each cross tree is built incrementally (BUILD_ALWAYS re-runs its own build
# tool, which does nothing when nothing changed). The outcome per platform is
# written to ${NTSMC_OUT}/ntsmc-platforms.json for ntsmc.build to show.
#
# Cross targets (only from an x86_64 Linux host, where Debian packages them):
#   x86_64-windows  mingw-w64 (Debian: gcc-mingw-w64-x86-64-win32)  FMI 3 x86_64-windows, FMI 2 win64
#   aarch64-linux   gcc-aarch64-linux-gnu                            FMI 3 aarch64-linux; FMI 2 defines no
#                   folder for it (its standard names are win32/64, linux32/64, darwin32/64), so the
#                   FMI 2 FMUs carry no aarch64 binary: on aarch64 use the FMI 3 FMUs, or rebuild the
#                   FMI 2 FMU from its sources/
#   x86_64-darwin   zig's C compiler (PyPI: ziglang; .venv, wheel build)  FMI 3 x86_64-darwin, FMI 2 darwin64
#   aarch64-darwin  the same zig                                             FMI 3 aarch64-darwin, and
#                   the arm64 half of FMI 2 darwin64 when LLVM's llvm-lipo is installed (Debian: llvm)
#                   zig is NTSMC_ZIG (ntsmc.build passes the ziglang wheel's) or zig on PATH; its cache
#                   is ${CMAKE_BINARY_DIR}/zig-cache, shared by both targets (toolchains/zig-macos.cmake)

set(NTSMC_CROSS "AUTO" CACHE STRING "cross-build the FMU binaries for the other platforms: AUTO, ON or OFF")
set_property(CACHE NTSMC_CROSS PROPERTY STRINGS AUTO ON OFF)
set(NTSMC_CROSS_OUT "${NTSMC_OUT}/cross")
set(NTSMC_CROSS_TARGETS "")
set(_ntsmc_platforms_json "")

include(ExternalProject)

string(TOLOWER "${CMAKE_SYSTEM_PROCESSOR}" _ntsmc_host_arch)
if(CMAKE_SYSTEM_NAME STREQUAL "Linux" AND _ntsmc_host_arch MATCHES "^(x86_64|amd64)$")
  set(_ntsmc_cross_host ON)
else()
  set(_ntsmc_cross_host OFF)
endif()

if(NOT NTSMC_ZIG AND NOT NTSMC_CROSS STREQUAL "OFF")
  find_program(NTSMC_ZIG NAMES zig)
endif()
set(NTSMC_ZIG_CACHE "${CMAKE_BINARY_DIR}/zig-cache")

# ntsmc_cross(<name> <FMI 3 folder> <FMI 2 folder or ""> <binary suffix> <Debian package> <compiler names...>)
# ntsmc_cross(<name> <FMI 3 folder> <FMI 2 folder or ""> <binary suffix> ZIG)  (the target: toolchains/<name>.cmake)
function(ntsmc_cross name fmi3 fmi2 suffix package)
  set(compilers ${ARGN})
  if(NTSMC_CROSS STREQUAL "OFF")
    set(reason "NTSMC_CROSS=OFF")
  elseif(NOT _ntsmc_cross_host)
    set(reason "cross builds are made from an x86_64 Linux host only")
  elseif(package STREQUAL "ZIG")
    if(NOT NTSMC_ZIG)
      set(reason "zig was not found (pip install ziglang==0.17.0, or give its path as NTSMC_ZIG)")
    endif()
  else()
    find_program(NTSMC_CROSS_CC_${name} NAMES ${compilers})
    if(NOT NTSMC_CROSS_CC_${name})
      list(JOIN compilers " or " _names)
      set(reason "no ${_names} on PATH (Debian: apt-get install ${package})")
    endif()
  endif()
  if(reason)
    if(NTSMC_CROSS STREQUAL "ON")
      message(FATAL_ERROR "NTSMC_CROSS=ON but ${name} cannot be built: ${reason}")
    endif()
    message(STATUS "ntsmc: ${name} binaries skipped: ${reason}")
    set(_ntsmc_platforms_json
      "${_ntsmc_platforms_json}, \"${name}\": {\"built\": false, \"reason\": \"${reason}\", \"fmi3\": \"${fmi3}\", \"fmi2\": \"${fmi2}\"}"
      PARENT_SCOPE)
    return()
  endif()
  if(package STREQUAL "ZIG")
    # the toolchain file writes the zig cc wrapper for the target into the cross build tree
    set(cc "${NTSMC_ZIG} cc")
    set(cc_args -DNTSMC_ZIG=${NTSMC_ZIG} -DNTSMC_ZIG_CACHE=${NTSMC_ZIG_CACHE})
  else()
    set(cc ${NTSMC_CROSS_CC_${name}})
    set(cc_args -DNTSMC_CROSS_CC=${cc})
  endif()
  message(STATUS "ntsmc: ${name} binaries cross-built with ${cc}")
  set(note "")
  if(NTSMC_CROSS_NOTE)  # what the caller wants said about this platform's binaries
    message(STATUS "ntsmc: ${NTSMC_CROSS_NOTE}")
    set(note ", \"note\": \"${NTSMC_CROSS_NOTE}\"")
  endif()
  set(out ${NTSMC_CROSS_OUT}/${name})
  set(byproducts)
  foreach(version 2 3)
    if(fmi${version})
      list(APPEND byproducts ${out}/fmi${version}/ntsmc_controller${suffix} ${out}/fmi${version}/ntsmc_plant${suffix})
      foreach(plant ntsmc_servo ntsmc_chain3 ntsmc_chain6)  # fmus.cmake's plants beyond the arm
        list(APPEND byproducts ${out}/fmi${version}/${plant}${suffix})
      endforeach()
    endif()
  endforeach()
  # the controllers for other joint counts (fmus.cmake)
  if(fmi2)
    foreach(n ${NTSMC_FMI2_JOINTS})
      list(APPEND byproducts ${out}/fmi2/ntsmc_controller_n${n}${suffix})
    endforeach()
  endif()
  if(fmi3)
    list(APPEND byproducts ${out}/fmi3/ntsmc_controller_n${suffix})
    # the clocked controllers (fmus.cmake)
    list(APPEND byproducts ${out}/fmi3/ntsmc_controller_clocked${suffix} ${out}/fmi3/ntsmc_controller_n_clocked${suffix})
  endif()
  if(suffix STREQUAL ".dll")
    list(APPEND byproducts ${out}/tests/ntsmc_fmi_loop.exe)
  else()
    list(APPEND byproducts ${out}/tests/ntsmc_fmi_loop)
  endif()
  set(make_program)
  if(CMAKE_MAKE_PROGRAM)
    set(make_program -DCMAKE_MAKE_PROGRAM=${CMAKE_MAKE_PROGRAM})
  endif()
  ExternalProject_Add(ntsmc_cross_${name}
    SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR}
    BINARY_DIR ${CMAKE_BINARY_DIR}/cross-${name}
    DOWNLOAD_COMMAND "" UPDATE_COMMAND "" INSTALL_COMMAND ""
    CMAKE_ARGS
      -DCMAKE_TOOLCHAIN_FILE=${CMAKE_CURRENT_SOURCE_DIR}/toolchains/${name}.cmake
      ${cc_args}
      -DCMAKE_BUILD_TYPE=${CMAKE_BUILD_TYPE}
      -DNTSMC_FMU_BINARIES_ONLY=ON
      -DNTSMC_BINARY_OUT=${out}
      -DNTSMC_FMI3_PLATFORM=${fmi3}
      -DNTSMC_FMI2_PLATFORM=${fmi2}
      -DFMI_INCLUDE_DIR=${FMI_INCLUDE_DIR}
      ${make_program}
    BUILD_COMMAND ${CMAKE_COMMAND} --build <BINARY_DIR> --parallel 2
    BUILD_ALWAYS ON
    BUILD_BYPRODUCTS ${byproducts})
  set(NTSMC_CROSS_TARGETS ${NTSMC_CROSS_TARGETS} ${name} PARENT_SCOPE)
  set(NTSMC_CROSS_${name}_FMI3 "${fmi3}" PARENT_SCOPE)
  set(NTSMC_CROSS_${name}_FMI2 "${fmi2}" PARENT_SCOPE)
  set(NTSMC_CROSS_${name}_SUFFIX "${suffix}" PARENT_SCOPE)
  set(_ntsmc_platforms_json
    "${_ntsmc_platforms_json}, \"${name}\": {\"built\": true, \"compiler\": \"${cc}\", \"fmi3\": \"${fmi3}\", \"fmi2\": \"${fmi2}\"${note}, \"out\": \"${out}\"}"
    PARENT_SCOPE)
endfunction()

ntsmc_cross(x86_64-windows x86_64-windows win64 .dll gcc-mingw-w64-x86-64-win32
  x86_64-w64-mingw32-gcc-win32 x86_64-w64-mingw32-gcc)
ntsmc_cross(aarch64-linux aarch64-linux "" .so gcc-aarch64-linux-gnu aarch64-linux-gnu-gcc)
ntsmc_cross(x86_64-darwin x86_64-darwin darwin64 .dylib ZIG)
# FMI 2.0 has one macOS folder, darwin64, for both CPUs (fmpy looks there on Apple silicon too): it
# holds a universal binary, x86_64 and arm64, which LLVM's lipo joins (fmus.cmake). Without it,
# darwin64 holds the x86_64 binary only and the record says so.
file(GLOB _ntsmc_llvm_bins LIST_DIRECTORIES true /usr/lib/llvm-*/bin)
find_program(NTSMC_LIPO NAMES llvm-lipo HINTS ${_ntsmc_llvm_bins})
if(NTSMC_LIPO)
  set(_ntsmc_darwin64_arm darwin64)
else()
  set(_ntsmc_darwin64_arm "")
  set(NTSMC_CROSS_NOTE "FMI 2.0 darwin64 holds x86_64 only: no llvm-lipo to add arm64 (Debian: apt-get install llvm)")
endif()
ntsmc_cross(aarch64-darwin aarch64-darwin "${_ntsmc_darwin64_arm}" .dylib ZIG)
unset(NTSMC_CROSS_NOTE)

string(REGEX REPLACE "^, " "" _ntsmc_platforms_json "${_ntsmc_platforms_json}")
file(MAKE_DIRECTORY ${NTSMC_OUT})
file(WRITE ${NTSMC_OUT}/ntsmc-platforms.json "{${_ntsmc_platforms_json}}\n")
