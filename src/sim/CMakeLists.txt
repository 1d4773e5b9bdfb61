mw_module(NAME sim PUBLIC mw::core)
