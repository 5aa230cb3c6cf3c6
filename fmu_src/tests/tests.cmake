# The C test drivers, built with the FMUs (included by CMakeLists.txt):
#   ntsmc_fmi_loop     the closed loop of two FMU binaries loaded at run time
#                      (fmi_loop.c); built for the host and, by cross.cmake,
#                      for every cross platform, so that each platform's
#                      binaries are run by tests/test_cross.py
#   ntsmc_alloc_probe  counts allocations in the set/get/doStep cycle
#                      (alloc_probe.c; glibc hosts only, not cross-built)
# They go to ${NTSMC_OUT}/tests/ (cross builds: ${NTSMC_BINARY_OUT}/tests/).
# fmi_cycle.c, the memory checkers' driver, is compiled by tests/test_memory.py
# itself: it needs sanitizer and valgrind variants of the FMU sources.

if(NTSMC_FMU_BINARIES_ONLY)
  set(_ntsmc_tests_out ${NTSMC_BINARY_OUT}/tests)
else()
  set(_ntsmc_tests_out ${NTSMC_OUT}/tests)
endif()

add_executable(ntsmc_fmi_loop ${CMAKE_CURRENT_SOURCE_DIR}/tests/fmi_loop.c)
target_include_directories(ntsmc_fmi_loop PRIVATE ${FMI_INCLUDE_DIR})
target_compile_options(ntsmc_fmi_loop PRIVATE ${NTSMC_WARNINGS} ${NTSMC_OPT})
target_link_libraries(ntsmc_fmi_loop PRIVATE ${CMAKE_DL_LIBS})
set_target_properties(ntsmc_fmi_loop PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${_ntsmc_tests_out})
if(WIN32 AND CMAKE_C_COMPILER_ID STREQUAL "GNU")
  target_link_options(ntsmc_fmi_loop PRIVATE -static-libgcc)  # runs where only the C runtime is installed
endif()

if(CMAKE_SYSTEM_NAME STREQUAL "Linux" AND NOT CMAKE_CROSSCOMPILING)
  add_executable(ntsmc_alloc_probe ${CMAKE_CURRENT_SOURCE_DIR}/tests/alloc_probe.c)
  target_include_directories(ntsmc_alloc_probe PRIVATE ${FMI_INCLUDE_DIR})
  # -O1 and no builtins: the counting wrappers must stay calls to glibc's entry points
  target_compile_options(ntsmc_alloc_probe PRIVATE ${NTSMC_WARNINGS} -O1 -fno-builtin)
  target_link_libraries(ntsmc_alloc_probe PRIVATE ${CMAKE_DL_LIBS})
  set_target_properties(ntsmc_alloc_probe PROPERTIES ENABLE_EXPORTS ON C_VISIBILITY_PRESET default
    RUNTIME_OUTPUT_DIRECTORY ${_ntsmc_tests_out})
endif()

if(CMAKE_SYSTEM_NAME STREQUAL "Linux" AND NOT CMAKE_CROSSCOMPILING)
  # libntsmc_ulp_shim.so: moves libm results by one ulp (ulp_shim.c), for the cross tolerance
  add_library(ntsmc_ulp_shim MODULE ${CMAKE_CURRENT_SOURCE_DIR}/tests/ulp_shim.c)
  target_compile_options(ntsmc_ulp_shim PRIVATE ${NTSMC_WARNINGS} -O1 -fno-builtin)
  target_link_libraries(ntsmc_ulp_shim PRIVATE ${CMAKE_DL_LIBS} ${MATH_LIBRARY})
  set_target_properties(ntsmc_ulp_shim PROPERTIES PREFIX "lib" C_VISIBILITY_PRESET default
    LIBRARY_OUTPUT_DIRECTORY ${_ntsmc_tests_out})
endif()

if(NOT CMAKE_CROSSCOMPILING AND NOT NTSMC_FMU_BINARIES_ONLY)
  # ntsmc_state_fields_<layout>: the field table of each controller layout's FMU state as JSON
  # (state_fields.c), built from the FMU's own sources with the layout's definitions (fmus.cmake)
  set(_ntsmc_layouts "controller_fmi2:2:" "controller_fmi3:3:" "controller_n_fmi3:3:NTSMC_FMI3_ARRAYS")
  foreach(n ${NTSMC_FMI2_JOINTS})
    list(APPEND _ntsmc_layouts "controller_n${n}_fmi2:2:NTSMC_FMI2_N=${n}")
  endforeach()
  foreach(layout ${_ntsmc_layouts})
    string(REPLACE ":" ";" _parts "${layout}")
    list(GET _parts 0 _name)
    list(GET _parts 1 _version)
    list(LENGTH _parts _nparts)
    set(_target ntsmc_state_fields_${_name})
    add_executable(${_target} ${CMAKE_CURRENT_SOURCE_DIR}/tests/state_fields.c ${NTSMC_FMI_DIR}/cosimulation.c
      ${CMAKE_CURRENT_SOURCE_DIR}/Controller/model.c ${NTSMC_CORE_SOURCES})
    target_include_directories(${_target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/Controller ${NTSMC_FMI_DIR}
      ${NTSMC_CORE_INCLUDE} ${FMI_INCLUDE_DIR})
    string(REGEX REPLACE "_fmi[23]$" "" _identifier "ntsmc_${_name}")
    target_compile_definitions(${_target} PRIVATE FMI_VERSION=${_version} "NTSMC_VARIANT_NAME=\"${_identifier}\"")
    if(_nparts GREATER 2)
      list(GET _parts 2 _define)
      if(_define)
        target_compile_definitions(${_target} PRIVATE ${_define})
      endif()
    endif()
    target_compile_options(${_target} PRIVATE ${NTSMC_WARNINGS})
    if(MATH_LIBRARY)
      target_link_libraries(${_target} PRIVATE ${MATH_LIBRARY})
    endif()
    set_target_properties(${_target} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${_ntsmc_tests_out})
  endforeach()
endif()
