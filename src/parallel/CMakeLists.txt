mw_module(NAME parallel PUBLIC mw::core)
