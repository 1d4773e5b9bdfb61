# tests of module wear
mw_add_test(NAME test_wear_volumes SOURCES test_volumes.cpp
            LIBS mw::wear mw::optimise LABELS wear unit TIMEOUT 60)
mw_add_test(NAME test_wear_tool SOURCES test_tool.cpp
            LIBS mw::wear_tool mw::liner mw::hdf5 fmt::fmt RANKS 1 2 LABELS wear mpi TIMEOUT 120)
mw_add_test(NAME test_wear_surrogate SOURCES test_surrogate.cpp
            LIBS mw::surrogate mw::output RANKS 1 2 LABELS wear mpi TIMEOUT 120)
