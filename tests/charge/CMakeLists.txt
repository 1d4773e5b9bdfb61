# tests of module charge
mw_add_test(NAME charge_place SOURCES test_charge.cpp LIBS mw::charge RANKS 1 2 LABELS charge
            TIMEOUT 120)
