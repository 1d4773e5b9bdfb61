mw_module(NAME integrate SOURCES verlet.cpp PUBLIC mw::core mw::particles)
