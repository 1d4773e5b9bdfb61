# tests of module contact: closed-form checks of the laws through the real integrator
mw_add_test(NAME test_contact_linear SOURCES test_linear.cpp
            LIBS mw::contact mw::integrate mw::geometry RANKS 1 2 LABELS contact TIMEOUT 120)
mw_add_test(NAME test_contact_hertz SOURCES test_hertz.cpp
            LIBS mw::contact mw::integrate mw::geometry RANKS 1 2 LABELS contact TIMEOUT 120)
mw_add_test(NAME test_contact_table SOURCES test_table.cpp
            LIBS mw::contact mw::integrate mw::geometry RANKS 1 2 LABELS contact TIMEOUT 60)
mw_add_test(NAME test_contact_batch SOURCES test_batch.cpp
            LIBS mw::contact RANKS 1 LABELS contact TIMEOUT 60)
