mw_module(NAME geometry PUBLIC mw::core)
