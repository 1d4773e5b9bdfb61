# tests of module neighbor (serial: the MPI pair rule across ranks is tested in tests/parallel)
mw_add_test(NAME test_neighbor
  SOURCES test_verlet.cpp test_pod_array.cpp test_pair_slots.cpp test_scratch.cpp
  LIBS mw::neighbor
  RANKS 1
  LABELS neighbor
  TIMEOUT 60)
