mw_module(NAME contact SOURCES table.cpp batch.cpp batch_wall.cpp coef_table.cpp contact_store.cpp
          PUBLIC mw::core mw::particles mw::neighbor mw::geometry PRIVATE fmt::fmt)
# The batch kernel (batch.hpp) must vectorise and give every instruction-set clone the scalar
# law's bits: no fused multiply-add, sqrt without errno, and the branch-free selects may be
# speculated (-fno-trapping-math: FP exceptions are never trapped in millwear).
set_source_files_properties(batch.cpp batch_wall.cpp PROPERTIES
  COMPILE_OPTIONS "-ffp-contract=off;-fno-math-errno;-fno-trapping-math")
