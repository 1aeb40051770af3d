# taskphase: batched CPU simulation and learners for curriculum RL from demonstrations.
cmake_minimum_required(VERSION 3.25)
project(taskphase VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(TP_NATIVE "Optimise for the build machine's instruction set (-march=native)" ON)
option(TP_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(TP_BUILD_TESTS "Build the GoogleTest suite" ON)
# libFuzzer harnesses of every parser (tests/fuzz/, docs/testing.md); needs clang. They also build
# without it as corpus replayers, which the GoogleTest builds run.
option(TP_FUZZ "Build the libFuzzer harnesses with coverage, ASan and UBSan (clang only)" OFF)

# Deterministic maths: never -ffast-math; keep FP contraction explicit so results do not
# depend on whether the compiler fuses a*b+c differently between call sites.
add_compile_options(-Wall -Wextra -ffp-contract=off)
if(TP_NATIVE)
  add_compile_options(-march=native)
endif()
if(TP_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(TP_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "TP_FUZZ=ON needs clang: cmake -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang")
  endif()
  # Every library is instrumented for coverage; only the harnesses link libFuzzer's main.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(PkgConfig REQUIRED)
find_package(Threads REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(box2d REQUIRED)
# Debian's BulletConfig.cmake is broken; CMake's own FindBullet module works.
find_package(Bullet REQUIRED MODULE)
find_package(SQLite3 REQUIRED)
pkg_check_modules(LUA REQUIRED IMPORTED_TARGET lua5.4-c++)
pkg_check_modules(LIBEDIT REQUIRED IMPORTED_TARGET libedit)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)
pkg_check_modules(FONTCONFIG REQUIRED IMPORTED_TARGET fontconfig)
# MPI is optional: without it every learner runs in one process as before (parallel/).
find_package(MPI COMPONENTS CXX QUIET)
option(TP_MPI "Build MPI data-parallel training (needs MPI, e.g. Debian's libopenmpi-dev)" ${MPI_CXX_FOUND})
if(TP_MPI AND NOT MPI_CXX_FOUND)
  message(FATAL_ERROR "TP_MPI=ON but no MPI was found: install libopenmpi-dev or pass -DTP_MPI=OFF")
endif()
if(TP_MPI)
  message(STATUS "MPI data-parallel training: built (MPI ${MPI_CXX_VERSION}, ${MPIEXEC_EXECUTABLE})")
else()
  message(STATUS "MPI data-parallel training: not built (no MPI found, or TP_MPI=OFF)")
endif()

# The version string stored with every run.
execute_process(COMMAND git describe --always --dirty --tags
                WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}
                OUTPUT_VARIABLE TP_GIT_VERSION OUTPUT_STRIP_TRAILING_WHITESPACE
                ERROR_QUIET)
if(NOT TP_GIT_VERSION)
  set(TP_GIT_VERSION "unknown")
endif()

set(TP_SOURCE_DIR ${CMAKE_SOURCE_DIR})
include_directories(${CMAKE_SOURCE_DIR})

# Layers, each linking only what it uses: tp_core <- tp_batch <- tp_learners <- tp_shell, and
# tp_core <- tp_engine (the domains and their registry) <- tp_shell; tp_parallel (the
# communicator, MPI behind it) <- tp_learners.
add_subdirectory(core)
add_subdirectory(parallel)
add_subdirectory(engine)
add_subdirectory(batch)
add_subdirectory(learners)
add_subdirectory(store)
add_subdirectory(sweep)
add_subdirectory(shell)
add_subdirectory(bench)
# The Python package; not under the sanitizers (an instrumented module cannot load into an
# uninstrumented interpreter).
if(NOT TP_SANITIZE)
  add_subdirectory(python)
endif()
# What ./setup.sh builds for users: the binary and, where pybind11 is found, the Python package
# (so `PYTHONPATH=build/python python3 -c "import taskphase"` works after it).
add_custom_target(user_programs)
add_dependencies(user_programs taskphase)
if(TARGET tp_python_core)
  add_dependencies(user_programs tp_python_core)
endif()

# `cmake --install build --prefix P`: the binary in P/bin, the scripts (which `taskphase run NAME`
# finds there) and the example queries in P/share/taskphase. The maps and arm models are compiled
# in, the schema too.
include(GNUInstallDirs)
install(TARGETS taskphase RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY scripts/ DESTINATION ${CMAKE_INSTALL_DATADIR}/taskphase/scripts)
install(DIRECTORY data/sql/ DESTINATION ${CMAKE_INSTALL_DATADIR}/taskphase/sql)
install(FILES LICENSE README.md CHANGELOG.md CITATION.cff DESTINATION ${CMAKE_INSTALL_DOCDIR})

if(TP_BUILD_TESTS OR TP_FUZZ)
  enable_testing()
endif()
if(TP_BUILD_TESTS)
  add_subdirectory(tests)
elseif(TP_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
