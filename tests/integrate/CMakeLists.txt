# tests of module integrate
mw_add_test(NAME test_integrate_verlet SOURCES test_verlet.cpp LIBS mw::integrate RANKS 1 2
            LABELS integrate TIMEOUT 60)
