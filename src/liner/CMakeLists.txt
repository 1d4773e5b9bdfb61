mw_module(NAME liner
  SOURCES lifter_grid.cpp mill.cpp profile_ops.cpp
  PUBLIC mw::core mw::geometry
  PRIVATE fmt::fmt)
