#tests of module parallel
mw_add_test(NAME test_parallel
            SOURCES test_migration.cpp test_halo.cpp test_rebalance.cpp test_comm.cpp
            LIBS mw::parallel mw::neighbor RANKS 1 2 4 LABELS parallel TIMEOUT 120)
