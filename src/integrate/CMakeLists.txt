mw_module(NAME integrate PUBLIC mw::core)
