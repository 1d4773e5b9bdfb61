mw_module(NAME contact SOURCES table.cpp PUBLIC mw::core mw::particles PRIVATE fmt::fmt)
