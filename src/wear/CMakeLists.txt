# wear: V(i,j) from energies, time scaling, calibration (mw::wear); the `millwear wear` tool logic
# is the separate target mw::wear_tool, which adds the optimiser and HDF5 on top.
mw_module(NAME wear
  SOURCES volumes.cpp
  PUBLIC mw::core
  PRIVATE fmt::fmt)
mw_module(NAME wear_tool
  SOURCES tool.cpp
  PUBLIC mw::wear mw::optimise
  PRIVATE fmt::fmt mw::hdf5)
