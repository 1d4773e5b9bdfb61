mw_module(NAME liner
  SOURCES lifter_grid.cpp mill.cpp
  PUBLIC mw::core mw::geometry
  PRIVATE fmt::fmt)
