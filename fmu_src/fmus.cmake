# The Controller and Plant FMUs, each for FMI 2.0 and FMI 3.0 co-simulation,
# packed into ${NTSMC_FMU_DIR}/ntsmc_<model>_fmi<2|3>.fmu. Included by
# CMakeLists.txt; the FMI headers are the vendored ones in include/.
#
# Each .fmu holds modelDescription.xml, binaries/<platform>/<id>.so|.dll for the
# host platform and for every platform cross.cmake built (NTSMC_CROSS_TARGETS),
# the C sources needed to rebuild it (FMI 3.0: sources/buildDescription.xml,
# FMI 2.0: the SourceFiles list in modelDescription.xml) and
# documentation/index.html. With NTSMC_FMU_BINARIES_ONLY (a cross build) only the
# binaries are built, into ${NTSMC_BINARY_OUT}/fmi<2|3>/. The two-joint controller is packed a second
# time, as ntsmc_controller_int_fmi<2|3>.fmu (TWIN below): its integer-coded twin for masters that ignore
# FMI enumerations.

if(NOT FMI_INCLUDE_DIR OR NOT EXISTS "${FMI_INCLUDE_DIR}/fmi2Functions.h" OR NOT EXISTS "${FMI_INCLUDE_DIR}/fmi3Functions.h")
  message(FATAL_ERROR "FMI_INCLUDE_DIR (${FMI_INCLUDE_DIR}) must hold fmi2Functions.h and fmi3Functions.h (the vendored include/)")
endif()
if(NOT DEFINED NTSMC_FMU_DIR)
  set(NTSMC_FMU_DIR "${NTSMC_OUT}/fmus")
endif()
if(NOT DEFINED NTSMC_BINARY_OUT)
  set(NTSMC_BINARY_OUT "${NTSMC_OUT}/binaries")
endif()

set(NTSMC_FMI_DIR ${CMAKE_CURRENT_SOURCE_DIR}/fmi)
# The FMI headers are the standard's, vendored as published: system headers, so that the warnings
# turned into errors are about this project's code. (clang, which makes the macOS binaries, warns on
# the `()` callback prototypes of fmi3FunctionTypes.h.) Also for the C test drivers (tests/tests.cmake).
include_directories(SYSTEM ${FMI_INCLUDE_DIR})

# the version of the FMUs is the package's (pyproject.toml beside fmu_src/)
# (or the one given: an installed package has no pyproject.toml)
if(NOT NTSMC_FMU_VERSION)
  set(NTSMC_FMU_VERSION "0")
endif()
if(NTSMC_FMU_VERSION STREQUAL "0" AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/../pyproject.toml)
  file(STRINGS ${CMAKE_CURRENT_SOURCE_DIR}/../pyproject.toml _ntsmc_version_line REGEX "^version *=")
  string(REGEX REPLACE "^version *= *\"([^\"]*)\".*" "\\1" _ntsmc_version "${_ntsmc_version_line}")
  if(_ntsmc_version)
    set(NTSMC_FMU_VERSION "${_ntsmc_version}")
  endif()
endif()

if(CMAKE_SYSTEM_NAME STREQUAL "Linux")
  string(TOLOWER "${CMAKE_SYSTEM_PROCESSOR}" _ntsmc_arch)
  if(_ntsmc_arch MATCHES "^(x86_64|amd64)$")
    set(_ntsmc_fmi3_platform x86_64-linux)
    set(_ntsmc_fmi2_platform linux64)
  else()
    set(_ntsmc_fmi3_platform ${_ntsmc_arch}-linux)
    set(_ntsmc_fmi2_platform linux64)
  endif()
elseif(CMAKE_SYSTEM_NAME STREQUAL "Darwin")
  # FMI 3.0 names Apple silicon aarch64-darwin, where CMake says arm64
  string(REGEX REPLACE "^arm64$" "aarch64" _ntsmc_arch "${CMAKE_SYSTEM_PROCESSOR}")
  set(_ntsmc_fmi3_platform ${_ntsmc_arch}-darwin)
  set(_ntsmc_fmi2_platform darwin64)
elseif(WIN32)
  set(_ntsmc_fmi3_platform x86_64-windows)
  set(_ntsmc_fmi2_platform win64)
endif()
# a cross build is told its folders (cross.cmake); an empty one is not built
if(DEFINED NTSMC_FMI3_PLATFORM)
  set(_ntsmc_fmi3_platform "${NTSMC_FMI3_PLATFORM}")
endif()
if(DEFINED NTSMC_FMI2_PLATFORM)
  set(_ntsmc_fmi2_platform "${NTSMC_FMI2_PLATFORM}")
endif()

# ntsmc_add_fmu(<Model folder> <model identifier> <FMI major version>
#               [XML <modelDescription template>] [BUILD <FMI 3.0 buildDescription.xml>]
#               [TWIN <modelDescription template of the integer-coded twin>]
#               [DEFINES <compile definitions>...] [SOURCES <extra C sources>...] [HEADERS <extra headers>...])
# The HEADERS are packed into sources/ beside the SOURCES, and their folders are on the include path.
# A variant (XML given) takes its instantiation token from its modelDescription.
# TWIN packs a second archive, <identifier>_int_fmi<version>.fmu, from the same stage (the same binaries, cross
# ones included, sources and documentation: no second compile) with that modelDescription, whose token is this
# one's: for masters that ignore enumerations, it declares them as integers (ntsmc/fmu_xml.py).
function(ntsmc_add_fmu model identifier version)
  cmake_parse_arguments(V "" "XML;BUILD;TWIN" "DEFINES;SOURCES;HEADERS" ${ARGN})
  set(model_dir ${CMAKE_CURRENT_SOURCE_DIR}/${model})
  set(header_dirs)
  foreach(h ${V_HEADERS})
    get_filename_component(d ${h} DIRECTORY)
    list(APPEND header_dirs ${d})
  endforeach()
  set(target ${identifier}_fmi${version})
  set(stage ${CMAKE_CURRENT_BINARY_DIR}/fmu/${target})
  set(fmu ${NTSMC_FMU_DIR}/${target}.fmu)
  set(platform ${_ntsmc_fmi${version}_platform})
  if(NOT platform)
    return()
  endif()

  set(sources ${NTSMC_FMI_DIR}/fmi${version}Functions.c ${NTSMC_FMI_DIR}/cosimulation.c ${model_dir}/model.c
              ${NTSMC_CORE_SOURCES} ${V_SOURCES})
  set(headers ${NTSMC_FMI_DIR}/model.h ${NTSMC_FMI_DIR}/variable_table.h ${model_dir}/config.h ${NTSMC_CORE_INCLUDE}/ntsmc_core.h
              ${NTSMC_CORE_INCLUDE}/ntsmc_actuator.h ${NTSMC_CORE_INCLUDE}/ntsmc_linalg.h
              ${NTSMC_CORE_INCLUDE}/ntsmc_contracts.h ${V_HEADERS})

  # macOS: a dylib (MH_DYLIB, like the Reference-FMUs' binaries), which CMake makes of a SHARED
  # library; its MODULE is a bundle (MH_BUNDLE) named .so
  if(APPLE)
    add_library(${target} SHARED ${sources})
  else()
    add_library(${target} MODULE ${sources})
  endif()
  target_include_directories(${target} PRIVATE ${model_dir} ${header_dirs} ${NTSMC_FMI_DIR} ${NTSMC_CORE_INCLUDE}
    ${FMI_INCLUDE_DIR})
  target_compile_definitions(${target} PRIVATE FMI_VERSION=${version} ${V_DEFINES})
  set(template ${model_dir}/FMI${version}.xml)
  if(V_XML)
    set(template ${V_XML})
    file(STRINGS ${template} token_line REGEX "(guid|instantiationToken)=\"")
    string(REGEX REPLACE ".*(guid|instantiationToken)=\"([^\"]*)\".*" "\\2" variant_token "${token_line}")
    target_compile_definitions(${target} PRIVATE "NTSMC_VARIANT_TOKEN=\"${variant_token}\""
      "NTSMC_VARIANT_NAME=\"${identifier}\"")
  endif()
  target_compile_options(${target} PRIVATE ${NTSMC_WARNINGS} ${NTSMC_OPT})
  if(NTSMC_FMU_BINARIES_ONLY)
    set(libdir ${NTSMC_BINARY_OUT}/fmi${version})
  else()
    set(libdir ${CMAKE_CURRENT_BINARY_DIR}/lib/${target})
  endif()
  set_target_properties(${target} PROPERTIES PREFIX "" OUTPUT_NAME ${identifier}
    LIBRARY_OUTPUT_DIRECTORY ${libdir} RUNTIME_OUTPUT_DIRECTORY ${libdir})
  if(NTSMC_IPO)
    set_property(TARGET ${target} PROPERTY INTERPROCEDURAL_OPTIMIZATION ON)
  endif()
  if(MATH_LIBRARY)
    target_link_libraries(${target} PRIVATE ${MATH_LIBRARY})
  endif()
  if(CMAKE_SYSTEM_NAME STREQUAL "Linux")
    # glibc floor 2.17 (see glibc_compat.h), only fmi2*/fmi3* exported, calls
    # inside the FMU bound inside it, nothing of libgcc needed at run time
    target_compile_options(${target} PRIVATE -include ${NTSMC_FMI_DIR}/glibc_compat.h)
    target_link_options(${target} PRIVATE "LINKER:--version-script=${NTSMC_FMI_DIR}/exports.map"
      "LINKER:--no-undefined" "LINKER:-Bsymbolic" -static-libgcc)
    set_target_properties(${target} PROPERTIES LINK_DEPENDS ${NTSMC_FMI_DIR}/exports.map)
    if(NTSMC_IPO AND CMAKE_C_COMPILER_ID STREQUAL "GNU")
      # one link-time partition: glibc_compat.h's .symver directives are top-level asm, which binds only the
      # calls of its own partition, so a call to pow or exp in another one would bind to glibc 2.29's
      target_link_options(${target} PRIVATE -flto-partition=one)
    endif()
  elseif(WIN32 AND CMAKE_C_COMPILER_ID STREQUAL "GNU")
    # mingw-w64: the DLL exports what the FMI headers mark __declspec(dllexport)
    # (the FMI API) and nothing else; libgcc is linked in, so it imports only
    # KERNEL32 and the C runtime (msvcrt); -s: no symbol table (a third of the size)
    target_link_options(${target} PRIVATE -static-libgcc "LINKER:--no-undefined" -s)
  elseif(APPLE)
    # the FMI API is the only code with default visibility (the FMI headers' FMI2_Export /
    # FMI3_Export), so it is all the dylib exports; an undefined symbol is a link error; libm is
    # part of libSystem, the one library it needs
    target_link_options(${target} PRIVATE "LINKER:-undefined,error")
    # its install name (LC_ID_DYLIB) @rpath/<id>.dylib, not the path it was built at
    set_target_properties(${target} PROPERTIES INSTALL_NAME_DIR "@rpath" BUILD_WITH_INSTALL_NAME_DIR ON)
  endif()
  if(NTSMC_FMU_BINARIES_ONLY)
    return()
  endif()

  # modelDescription.xml from the template: the token is the one in config.h
  file(STRINGS ${model_dir}/config.h token_line REGEX "#define INSTANTIATION_TOKEN \"")
  string(REGEX REPLACE ".*\"(.*)\".*" "\\1" INSTANTIATION_TOKEN "${token_line}")
  set(md ${CMAKE_CURRENT_BINARY_DIR}/fmu/${target}.modelDescription.xml)
  configure_file(${template} ${md} @ONLY)

  set(extra_sources)
  if(version EQUAL 3)
    if(V_BUILD)
      set(extra_sources ${V_BUILD})
    else()
      set(extra_sources ${model_dir}/buildDescription.xml)
    endif()
  endif()
  set(doc ${model_dir}/documentation/index.html)

  # the binaries of the cross builds (cross.cmake) for this FMI version; where two builds fill one
  # folder (FMI 2.0 darwin64: x86_64 and arm64) llvm-lipo joins them into one universal binary
  set(cross_copy)
  set(cross_depends)
  set(folders)
  foreach(cross ${NTSMC_CROSS_TARGETS})
    set(folder ${NTSMC_CROSS_${cross}_FMI${version}})
    if(folder)
      set(suffix_${folder} ${NTSMC_CROSS_${cross}_SUFFIX})
      set(bin ${NTSMC_CROSS_OUT}/${cross}/fmi${version}/${identifier}${suffix_${folder}})
      list(APPEND folders ${folder})
      list(APPEND bins_${folder} ${bin})
      list(APPEND cross_depends ${bin} ntsmc_cross_${cross})
    endif()
  endforeach()
  list(REMOVE_DUPLICATES folders)
  foreach(folder ${folders})
    list(APPEND cross_copy COMMAND ${CMAKE_COMMAND} -E make_directory ${stage}/binaries/${folder})
    list(LENGTH bins_${folder} count)
    if(count EQUAL 1)
      list(APPEND cross_copy COMMAND ${CMAKE_COMMAND} -E copy ${bins_${folder}} ${stage}/binaries/${folder}/)
    else()
      list(APPEND cross_copy COMMAND ${NTSMC_LIPO} -create ${bins_${folder}}
        -output ${stage}/binaries/${folder}/${identifier}${suffix_${folder}})
    endif()
  endforeach()

  add_custom_command(OUTPUT ${fmu}
    COMMAND ${CMAKE_COMMAND} -E rm -rf ${stage}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${stage}/binaries/${platform} ${stage}/sources ${stage}/documentation
      ${NTSMC_FMU_DIR}
    COMMAND ${CMAKE_COMMAND} -E copy $<TARGET_FILE:${target}> ${stage}/binaries/${platform}/
    ${cross_copy}
    COMMAND ${CMAKE_COMMAND} -E copy ${sources} ${headers} ${extra_sources} ${stage}/sources/
    COMMAND ${CMAKE_COMMAND} -E copy ${md} ${stage}/modelDescription.xml
    COMMAND ${CMAKE_COMMAND} -E copy ${doc} ${stage}/documentation/index.html
    COMMAND ${CMAKE_COMMAND} -E rm -f ${fmu}
    COMMAND ${CMAKE_COMMAND} -E chdir ${stage}
      ${CMAKE_COMMAND} -E tar cf ${fmu} --format=zip modelDescription.xml binaries sources documentation
    DEPENDS ${target} ${md} ${headers} ${extra_sources} ${doc} ${cross_depends}
    COMMENT "Packing ${target}.fmu"
    VERBATIM)
  add_custom_target(${target}_fmu ALL DEPENDS ${fmu})

  if(V_TWIN)
    set(twin ${identifier}_int_fmi${version})
    set(twin_stage ${CMAKE_CURRENT_BINARY_DIR}/fmu/${twin})
    set(twin_fmu ${NTSMC_FMU_DIR}/${twin}.fmu)
    set(twin_md ${CMAKE_CURRENT_BINARY_DIR}/fmu/${twin}.modelDescription.xml)
    configure_file(${V_TWIN} ${twin_md} @ONLY)
    add_custom_command(OUTPUT ${twin_fmu}
      COMMAND ${CMAKE_COMMAND} -E rm -rf ${twin_stage}
      COMMAND ${CMAKE_COMMAND} -E copy_directory ${stage} ${twin_stage}
      COMMAND ${CMAKE_COMMAND} -E copy ${twin_md} ${twin_stage}/modelDescription.xml
      COMMAND ${CMAKE_COMMAND} -E rm -f ${twin_fmu}
      COMMAND ${CMAKE_COMMAND} -E chdir ${twin_stage}
        ${CMAKE_COMMAND} -E tar cf ${twin_fmu} --format=zip modelDescription.xml binaries sources documentation
      DEPENDS ${fmu} ${twin_md}
      COMMENT "Packing ${twin}.fmu (the binaries of ${target}.fmu)"
      VERBATIM)
    add_custom_target(${twin}_fmu ALL DEPENDS ${twin_fmu})
  endif()
endfunction()

foreach(version 2 3)
  ntsmc_add_fmu(Controller ntsmc_controller ${version} TWIN ${CMAKE_CURRENT_SOURCE_DIR}/Controller/variants/FMI${version}_int.xml)
  ntsmc_add_fmu(Plant ntsmc_plant ${version} HEADERS ${NTSMC_FMI_DIR}/plant_step.h)
endforeach()

# The plants beyond the arm (core/ntsmc_plants.c): the servo, and the n-link chain at build-time
# sizes, each size with its templates and chain_size.h in Chain/ntsmc_chain<n>/ (written from
# ntsmc/registry.py by python -m ntsmc.plants.fmi_xml).
set(_ntsmc_plants SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/core/ntsmc_plants.c)
set(_ntsmc_plants_h ${CMAKE_CURRENT_SOURCE_DIR}/core/ntsmc_plants.h ${NTSMC_FMI_DIR}/plant_step.h)
foreach(version 2 3)
  ntsmc_add_fmu(Servo ntsmc_servo ${version} ${_ntsmc_plants} HEADERS ${_ntsmc_plants_h})
  foreach(n 3 6)
    set(_variant ${CMAKE_CURRENT_SOURCE_DIR}/Chain/ntsmc_chain${n})
    ntsmc_add_fmu(Chain ntsmc_chain${n} ${version} XML ${_variant}/FMI${version}.xml BUILD ${_variant}/buildDescription.xml
      ${_ntsmc_plants} HEADERS ${_ntsmc_plants_h} ${_variant}/chain_size.h)
  endforeach()
endforeach()

# The controller for other joint counts, from the same sources: FMI 2.0 with
# scalar variables q[1]..q[n] (NTSMC_FMI2_N = n), and FMI 3.0 with array variables
# sized by the structural parameter n. Their modelDescription.xml files are
# generated from ntsmc/registry.py (python -m ntsmc.fmu_xml) into Controller/variants/.
foreach(n ${NTSMC_FMI2_JOINTS})
  ntsmc_add_fmu(Controller ntsmc_controller_n${n} 2 XML ${CMAKE_CURRENT_SOURCE_DIR}/Controller/variants/FMI2_n${n}.xml
    DEFINES NTSMC_FMI2_N=${n})
endforeach()
ntsmc_add_fmu(Controller ntsmc_controller_n 3 XML ${CMAKE_CURRENT_SOURCE_DIR}/Controller/variants/FMI3_arrays.xml
  BUILD ${CMAKE_CURRENT_SOURCE_DIR}/Controller/variants/buildDescription.xml DEFINES NTSMC_FMI3_ARRAYS)

# The clocked controllers (FMI 3.0 only): the two-joint and the array controller with the sample clock, a
# time-based periodic clock of interval Ts, for Co-Simulation with event mode and Scheduled Execution
# (NTSMC_CLOCKED). FMI 3.0 requires eventModeUsed for an FMU with clocks, so a master without clocks uses
# the controllers above, which stay as they are.
set(_ntsmc_variants ${CMAKE_CURRENT_SOURCE_DIR}/Controller/variants)
ntsmc_add_fmu(Controller ntsmc_controller_clocked 3 XML ${_ntsmc_variants}/clocked/FMI3.xml
  BUILD ${_ntsmc_variants}/clocked/buildDescription.xml DEFINES NTSMC_CLOCKED)
ntsmc_add_fmu(Controller ntsmc_controller_n_clocked 3 XML ${_ntsmc_variants}/n_clocked/FMI3.xml
  BUILD ${_ntsmc_variants}/n_clocked/buildDescription.xml DEFINES NTSMC_FMI3_ARRAYS NTSMC_CLOCKED)
