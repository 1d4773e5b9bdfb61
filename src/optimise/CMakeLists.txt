mw_module(NAME optimise PUBLIC mw::core)
