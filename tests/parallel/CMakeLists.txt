# tests/parallel: data-parallel training. The single-process tests need no MPI; the `mpi` ones
# run under mpirun on 2 ranks and exist only when MPI is built (TP_MPI).
tp_add_gtest(test_parallel_single test_parallel_single.cpp LIBS tp_learners tp_batch LABELS fast)
if(TP_MPI)
  add_executable(test_parallel_mpi test_parallel_mpi.cpp)
  target_link_libraries(test_parallel_mpi PRIVATE tp_learners tp_batch GTest::gtest)
  # Root in containers and CI needs --allow-run-as-root; --oversubscribe lets 2 ranks run on a
  # machine that reports fewer slots.
  add_test(NAME parallel_mpi
           COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} 2 --allow-run-as-root
                   --oversubscribe $<TARGET_FILE:test_parallel_mpi>)
  set_tests_properties(parallel_mpi PROPERTIES LABELS mpi TIMEOUT 300)
  # The sums themselves on 2 and 3 ranks (3: a rank count that divides no buffer evenly).
  add_executable(test_parallel_allreduce test_parallel_allreduce.cpp)
  target_link_libraries(test_parallel_allreduce PRIVATE tp_parallel tp_core GTest::gtest)
  foreach(np 2 3)
    add_test(NAME parallel_allreduce_np${np}
             COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} ${np} --allow-run-as-root
                     --oversubscribe $<TARGET_FILE:test_parallel_allreduce>)
    set_tests_properties(parallel_allreduce_np${np} PROPERTIES LABELS mpi TIMEOUT 300)
  endforeach()
endif()
tp_add_gtest(test_parallel_threads test_parallel_threads.cpp LIBS tp_learners tp_batch LABELS fast)
# The AIRL discriminator the same way.
tp_add_gtest(test_parallel_airl test_parallel_airl.cpp LIBS tp_learners tp_batch LABELS fast)
