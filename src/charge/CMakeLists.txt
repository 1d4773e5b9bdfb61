mw_module(NAME charge PUBLIC mw::core)
