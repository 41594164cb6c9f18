cmake_minimum_required(VERSION 3.25)
project(granmps VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(GRANMPS_WERROR "Treat warnings as errors" OFF)
option(GRANMPS_BUILD_TESTS "Build the test suite" ON)
option(GRANMPS_PYTHON "Build the Python module (pybind11) into <build dir>/python" ON)

find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(fmt REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)
# hypre (BoomerAMG, the algebraic multigrid preconditioner) and the MPI it is built on: Debian's
# libhypre-dev ships no CMake or pkg-config file, so find its header and library directly.
find_package(MPI REQUIRED COMPONENTS CXX)
find_path(HYPRE_INCLUDE_DIR HYPRE.h PATH_SUFFIXES hypre REQUIRED)
find_library(HYPRE_LIBRARY HYPRE REQUIRED)
# Zoltan (Trilinos; Debian's libtrilinos-zoltan-dev): the partitioner of the particles among MPI
# processes (neighbors/partition.cpp).
find_path(ZOLTAN_INCLUDE_DIR zoltan.h PATH_SUFFIXES trilinos REQUIRED)
find_library(ZOLTAN_LIBRARY trilinos_zoltan REQUIRED)

add_library(granmps_warnings INTERFACE)
target_compile_options(granmps_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow
                       -Wnon-virtual-dtor -Wno-unknown-pragmas)
if(GRANMPS_WERROR)
  target_compile_options(granmps_warnings INTERFACE -Werror)
endif()

file(GLOB_RECURSE GRANMPS_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/src/*.cpp)
add_library(granmps_lib STATIC ${GRANMPS_SOURCES})
target_include_directories(granmps_lib PUBLIC ${CMAKE_SOURCE_DIR}/src)
target_link_libraries(granmps_lib
  PUBLIC OpenMP::OpenMP_CXX Eigen3::Eigen fmt::fmt nlohmann_json::nlohmann_json
         tomlplusplus::tomlplusplus PkgConfig::CAIRO MPI::MPI_CXX
  PRIVATE granmps_warnings ${HYPRE_LIBRARY} ${ZOLTAN_LIBRARY})
target_include_directories(granmps_lib SYSTEM PRIVATE ${HYPRE_INCLUDE_DIR} ${ZOLTAN_INCLUDE_DIR})
target_compile_definitions(granmps_lib PUBLIC GRANMPS_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
# No errno from the math functions (nothing reads it): sqrt then compiles to one instruction
# without a call path for negative arguments, in every neighbour loop (docs/performance.md).
target_compile_options(granmps_lib PUBLIC -fno-math-errno)

add_executable(granmps apps/granmps.cpp)
target_link_libraries(granmps PRIVATE granmps_lib CLI11::CLI11 granmps_warnings)

# The Python module (issue #27, docs/python.md): the package granmps in <build dir>/python, its
# Python files copied from python/granmps and its C++ core granmps/_core (python/module.cpp)
# linked with the same library as the command. Debian's interpreter, whose numpy, matplotlib and
# pytest the set-up installs; the extension also loads in any other CPython 3.11.
if(GRANMPS_PYTHON)
  if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python_EXECUTABLE /usr/bin/python3)
  endif()
  set(PYBIND11_FINDPYTHON ON)
  find_package(Python COMPONENTS Interpreter Development.Module REQUIRED)
  find_package(pybind11 CONFIG REQUIRED)
  # The library goes into a shared object too. Without semantic interposition the compiler
  # inlines and calls within the library as it does for the executable (Debian builds PIE).
  set_target_properties(granmps_lib PROPERTIES POSITION_INDEPENDENT_CODE ON)
  target_compile_options(granmps_lib PUBLIC -fno-semantic-interposition)
  set(GRANMPS_PYTHON_DIR ${CMAKE_BINARY_DIR}/python)
  pybind11_add_module(granmps_python MODULE NO_EXTRAS python/module.cpp)
  set_target_properties(granmps_python PROPERTIES OUTPUT_NAME _core
                        LIBRARY_OUTPUT_DIRECTORY ${GRANMPS_PYTHON_DIR}/granmps)
  target_link_libraries(granmps_python PRIVATE granmps_lib granmps_warnings)
  target_compile_definitions(granmps_python PRIVATE GRANMPS_VERSION="${PROJECT_VERSION}")
  file(GLOB GRANMPS_PY_FILES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/python/granmps/*.py)
  set(GRANMPS_PY_COPIES)
  foreach(py ${GRANMPS_PY_FILES})
    get_filename_component(name ${py} NAME)
    add_custom_command(OUTPUT ${GRANMPS_PYTHON_DIR}/granmps/${name}
                       COMMAND ${CMAKE_COMMAND} -E copy_if_different ${py}
                               ${GRANMPS_PYTHON_DIR}/granmps/${name}
                       DEPENDS ${py})
    list(APPEND GRANMPS_PY_COPIES ${GRANMPS_PYTHON_DIR}/granmps/${name})
  endforeach()
  add_custom_target(granmps_python_files ALL DEPENDS ${GRANMPS_PY_COPIES})
  # The command of this build: granmps.sweep starts it, as `granmps sweep` starts runs.
  file(GENERATE OUTPUT ${GRANMPS_PYTHON_DIR}/granmps/executable.txt
       CONTENT "$<TARGET_FILE:granmps>\n")
  add_dependencies(granmps_python granmps_python_files granmps)
endif()

if(GRANMPS_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  file(GLOB GRANMPS_TESTS CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tests/*.cpp)
  add_executable(granmps_tests ${GRANMPS_TESTS})
  target_link_libraries(granmps_tests PRIVATE granmps_lib GTest::gtest GTest::gtest_main
                        granmps_warnings)
  # Tests of signals, restarts and exit codes drive the executable, as a user would.
  target_compile_definitions(granmps_tests PRIVATE GRANMPS_EXE="$<TARGET_FILE:granmps>")
  add_dependencies(granmps_tests granmps)
  gtest_discover_tests(granmps_tests DISCOVERY_TIMEOUT 60
                       PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=1")
  # The distributed linear solve over MPI processes (issue #26), as `mpirun -np 2` runs it; as
  # root (CI) Open MPI needs to be told that this is allowed.
  foreach(mpi_test distributed_pcg:DistributedPcgMatchesOneProcess
                   rcb_balance:RcbKeepsTheRanksBalancedThroughTheCollapse
                   migrate:MigrationMovesEveryParticleWithItsFields
                   halo:HaloHoldsEveryNeighbourOfTheOwnParticles
                   distributed_step:DistributedStepMatchesOneProcess)
    string(REPLACE ":" ";" parts ${mpi_test})
    list(GET parts 0 program)
    list(GET parts 1 name)
    add_executable(granmps_mpi_${program} tests/mpi/${program}.cpp)
    target_link_libraries(granmps_mpi_${program} PRIVATE granmps_lib ${HYPRE_LIBRARY}
                          MPI::MPI_CXX granmps_warnings)
    target_include_directories(granmps_mpi_${program} SYSTEM PRIVATE ${HYPRE_INCLUDE_DIR})
    add_test(NAME Mpi.${name} COMMAND ${MPIEXEC_EXECUTABLE} --oversubscribe -np 2
                                      $<TARGET_FILE:granmps_mpi_${program}>)
    set_tests_properties(Mpi.${name} PROPERTIES ENVIRONMENT
      "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMP_NUM_THREADS=1")
  endforeach()
  # The Python module's tests (tests/python, pytest), one ctest entry per file.
  if(GRANMPS_PYTHON)
    file(GLOB GRANMPS_PY_TESTS CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tests/python/test_*.py)
    foreach(py_test ${GRANMPS_PY_TESTS})
      get_filename_component(name ${py_test} NAME_WE)
      add_test(NAME Python.${name} COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider
                                           ${py_test}
               WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
      set_tests_properties(Python.${name} PROPERTIES ENVIRONMENT
        "PYTHONPATH=${GRANMPS_PYTHON_DIR};GRANMPS_EXE=$<TARGET_FILE:granmps>;GRANMPS_SOURCE_DIR=${CMAKE_SOURCE_DIR};OMP_NUM_THREADS=1")
    endforeach()
  endif()
  # `mpirun -np 2 granmps run` against one process: the column, the dam break, restarts across
  # process counts and a killed process (tests/mpi/test_distributed_runs.py, pytest).
  if(GRANMPS_PYTHON)
    add_test(NAME Mpi.RunsMatchOneProcess
             COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider
                     ${CMAKE_SOURCE_DIR}/tests/mpi/test_distributed_runs.py
             WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
    set_tests_properties(Mpi.RunsMatchOneProcess PROPERTIES ENVIRONMENT
      "GRANMPS_EXE=$<TARGET_FILE:granmps>;GRANMPS_SOURCE_DIR=${CMAKE_SOURCE_DIR};MPIEXEC=${MPIEXEC_EXECUTABLE}")
  endif()
  # The layer order of docs/architecture.md: includes point down, and the check catches one
  # that does not.
  add_test(NAME Layers.IncludesPointDown COMMAND ${CMAKE_SOURCE_DIR}/scripts/check_layers.sh)
  add_test(NAME Layers.PlantedUpwardIncludeFails
           COMMAND ${CMAKE_SOURCE_DIR}/scripts/check_layers.sh --self-test)
endif()

# The case-parser fuzz target (libFuzzer, clang only): cmake --preset fuzz, then
# cmake --build --preset fuzz; scripts/fuzz.sh runs it for a bounded time.
option(GRANMPS_FUZZ "build the libFuzzer target of the case parser (clang)" OFF)
if(GRANMPS_FUZZ)
  # The parser and what declares its keys: the key table, the case types and the rheology laws.
  file(GLOB GRANMPS_PARSER_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/src/config/*.cpp
       ${CMAKE_SOURCE_DIR}/src/cases/*.cpp ${CMAKE_SOURCE_DIR}/src/physics/rheology*.cpp
       ${CMAKE_SOURCE_DIR}/src/physics/wall_lattice.cpp
       ${CMAKE_SOURCE_DIR}/src/physics/laws/*.cpp)
  add_executable(fuzz_case_parser tests/fuzz/fuzz_case_parser.cpp ${GRANMPS_PARSER_SOURCES})
  target_include_directories(fuzz_case_parser PRIVATE ${CMAKE_SOURCE_DIR}/src)
  target_compile_options(fuzz_case_parser PRIVATE -fsanitize=fuzzer,address,undefined
                                                  -fno-sanitize-recover=undefined)
  target_link_options(fuzz_case_parser PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(fuzz_case_parser PRIVATE fmt::fmt tomlplusplus::tomlplusplus
                                                 granmps_warnings)
endif()
