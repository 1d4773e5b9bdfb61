# Ball charge generation (PHYSICS.md §3, INTERFACE.md [charge]).
mw_module(NAME charge SOURCES charge.cpp PUBLIC mw::core PRIVATE fmt::fmt)
