mw_module(NAME liner PUBLIC mw::core)
