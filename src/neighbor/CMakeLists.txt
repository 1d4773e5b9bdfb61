mw_module(NAME neighbor
  SOURCES cell_list.cpp verlet_list.cpp spatial_sort.cpp
  PUBLIC mw::core mw::particles
  PRIVATE fmt::fmt)
