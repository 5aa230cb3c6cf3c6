# Cross build for 64-bit Arm Linux (glibc) with Debian's gcc-aarch64-linux-gnu. Used by
# CMakeLists.txt's cross builds; also works by hand:
#   cmake -S fmu_src -B build-arm -DCMAKE_TOOLCHAIN_FILE=fmu_src/toolchains/aarch64-linux.cmake -DNTSMC_FMU_BINARIES_ONLY=ON
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
if(NOT NTSMC_CROSS_CC)
  find_program(NTSMC_CROSS_CC NAMES aarch64-linux-gnu-gcc REQUIRED)
endif()
set(CMAKE_C_COMPILER ${NTSMC_CROSS_CC})
set(CMAKE_FIND_ROOT_PATH /usr/aarch64-linux-gnu)
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
