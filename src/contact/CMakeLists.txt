mw_module(NAME contact PUBLIC mw::core)
