# Cross build for 64-bit Windows with Debian's mingw-w64 (gcc-mingw-w64-x86-64-win32:
# the win32 thread model, so nothing links libwinpthread). Used by CMakeLists.txt's
# cross builds; also works by hand:
#   cmake -S fmu_src -B build-win -DCMAKE_TOOLCHAIN_FILE=fmu_src/toolchains/x86_64-windows.cmake -DNTSMC_FMU_BINARIES_ONLY=ON
set(CMAKE_SYSTEM_NAME Windows)
set(CMAKE_SYSTEM_PROCESSOR x86_64)
if(NOT NTSMC_CROSS_CC)
  find_program(NTSMC_CROSS_CC NAMES x86_64-w64-mingw32-gcc-win32 x86_64-w64-mingw32-gcc REQUIRED)
endif()
set(CMAKE_C_COMPILER ${NTSMC_CROSS_CC})
get_filename_component(_ntsmc_bin ${NTSMC_CROSS_CC} DIRECTORY)
find_program(CMAKE_RC_COMPILER NAMES x86_64-w64-mingw32-windres HINTS ${_ntsmc_bin})
set(CMAKE_FIND_ROOT_PATH /usr/x86_64-w64-mingw32)
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
