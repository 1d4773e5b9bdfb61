# tests of module output
mw_add_test(NAME output_h5file SOURCES test_h5file.cpp LIBS mw::output RANKS 1 2 4
            LABELS output TIMEOUT 60)
