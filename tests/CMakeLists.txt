# tests/: the GoogleTest suite, one folder per area. Each tests/<area>/CMakeLists.txt registers its
# executables with gtest_discover_tests.
#
# Label convention (ctest -L / -LE):
#   fast  - every test that finishes in a few seconds even under ASan+UBSan; the sanitizer build
#           of ./test.sh runs `ctest -L fast`. Give it to a test unless it is slow.
#   slow  - tests that need longer (multi-second simulations, statistics); run in the Release
#           build only. Keep them rare: the whole suite must stay far below 20 minutes.
#   mpi   - run under mpirun on 2 ranks (tests/parallel), registered only when MPI is built.
# Use tp_add_gtest() below so every test gets a label:
#   tp_add_gtest(test_tank_rules test_tank_rules.cpp LIBS tp_engine LABELS fast)
find_package(GTest REQUIRED)
include(GoogleTest)

# tp_add_gtest(NAME source... LIBS lib... [LABELS fast|slow] [TIMEOUT seconds])
function(tp_add_gtest name)
  cmake_parse_arguments(T "" "TIMEOUT" "LIBS;LABELS" ${ARGN})
  if(NOT T_LABELS)
    set(T_LABELS fast)
  endif()
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 120)
  endif()
  add_executable(${name} ${T_UNPARSED_ARGUMENTS})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE TP_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  gtest_discover_tests(${name} PROPERTIES LABELS "${T_LABELS}" TIMEOUT ${T_TIMEOUT}
                       DISCOVERY_TIMEOUT 60)
endfunction()

file(GLOB tp_test_areas LIST_DIRECTORIES true CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(dir ${tp_test_areas})
  if(IS_DIRECTORY ${dir} AND EXISTS ${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
