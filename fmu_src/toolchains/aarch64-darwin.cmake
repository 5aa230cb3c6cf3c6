# Cross build for macOS on Apple silicon (arm64) with zig's C compiler (see zig-macos.cmake); macOS 11 or newer.
set(NTSMC_ZIG_TARGET aarch64-macos.11.0)
include(${CMAKE_CURRENT_LIST_DIR}/zig-macos.cmake)
