mw_module(NAME neighbor PUBLIC mw::core)
