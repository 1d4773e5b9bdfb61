# tests of module geometry
mw_add_test(NAME geometry_tests
  SOURCES test_triangle.cpp test_surface_contact.cpp test_mesh_io.cpp test_mesh_check.cpp
          test_walls.cpp
  LIBS mw::geometry
  RANKS 1
  LABELS geometry
  TIMEOUT 60)
