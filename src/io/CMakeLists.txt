# io: the TOML case file (schema, validation, --set overrides). toml++ stays private to this module.
mw_module(NAME io
  SOURCES case.cpp
  PUBLIC mw::core
  PRIVATE tomlplusplus::tomlplusplus fmt::fmt)
