# Cross build for macOS on Intel (x86_64) with zig's C compiler (see zig-macos.cmake); macOS 11 or newer.
set(NTSMC_ZIG_TARGET x86_64-macos.11.0)
include(${CMAKE_CURRENT_LIST_DIR}/zig-macos.cmake)
