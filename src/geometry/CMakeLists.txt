mw_module(NAME geometry
  SOURCES surface_mesh.cpp mesh_io.cpp walls.cpp cgal_mesh_check.cpp
  PUBLIC mw::core
  PRIVATE fmt::fmt CGAL::CGAL)
