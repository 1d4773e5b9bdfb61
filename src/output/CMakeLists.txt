# Parallel HDF5 result/checkpoint files and XDMF (docs/output.md).
mw_module(NAME output
  SOURCES h5file.cpp h5_reader.cpp particles.cpp xdmf.cpp
  PUBLIC mw::core mw::particles MPI::MPI_CXX mw::hdf5
  PRIVATE fmt::fmt)
