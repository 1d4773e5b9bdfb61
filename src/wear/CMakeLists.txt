# wear: V(i,j) from energies, time scaling, calibration (mw::wear); the `millwear wear` tool logic
# is the separate target mw::wear_tool, which adds the optimiser and HDF5 on top.
mw_module(NAME wear
  SOURCES volumes.cpp
  PUBLIC mw::core
  PRIVATE fmt::fmt)
mw_module(NAME wear_tool
  SOURCES tool.cpp
  PUBLIC mw::wear mw::optimise
  PRIVATE fmt::fmt mw::output mw::liner)
# surrogate: the semi-empirical wear model of thesis Ch. 9 (docs/models.md §1), its fit from DEM
# wear results and its model file
mw_module(NAME surrogate
  SOURCES surrogate.cpp surrogate_io.cpp
  PUBLIC mw::core MPI::MPI_CXX
  PRIVATE fmt::fmt mw::output tomlplusplus::tomlplusplus)
