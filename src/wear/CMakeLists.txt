mw_module(NAME wear PUBLIC mw::core)
