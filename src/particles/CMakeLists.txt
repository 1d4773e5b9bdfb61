mw_module(NAME particles PUBLIC mw::core)
