# tests of module liner
mw_add_test(NAME liner_tests
  SOURCES test_lifter_grid.cpp test_mill.cpp test_profile_ops.cpp
  LIBS mw::liner mw::geometry
  RANKS 1
  LABELS liner
  TIMEOUT 60)
