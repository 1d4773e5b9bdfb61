mw_module(NAME output PUBLIC mw::core)
