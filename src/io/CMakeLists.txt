mw_module(NAME io PUBLIC mw::core)
