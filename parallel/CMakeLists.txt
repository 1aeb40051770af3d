# parallel/: the communicator of data-parallel training. learners/ see only communicator.h; the
# MPI implementation is compiled only when CMake found MPI (TP_MPI), else a stand-in says so.
if(TP_MPI)
  add_library(tp_parallel STATIC communicator.cpp mpi_communicator.cpp)
  target_link_libraries(tp_parallel PRIVATE MPI::MPI_CXX)
else()
  add_library(tp_parallel STATIC communicator.cpp no_mpi.cpp)
endif()
