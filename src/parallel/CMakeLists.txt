mw_module(NAME parallel
  SOURCES comm.cpp halo_plan.cpp slab_decomposition.cpp
  PUBLIC mw::core mw::particles MPI::MPI_CXX
  PRIVATE fmt::fmt)
