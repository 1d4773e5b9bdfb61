mw_add_test(NAME test_engine SOURCES test_engine.cpp LIBS mw::sim RANKS 1 2 LABELS engine
            TIMEOUT 600)
