mw_module(NAME sim
  SOURCES engine.cpp mill_walls.cpp scene.cpp scene_mill.cpp scene_plan.cpp lifters.cpp run.cpp results.cpp results_mill.cpp check.cpp checkpoint.cpp window.cpp wear_cycle.cpp
          surrogate_run.cpp wear_life.cpp calibrate.cpp ball_wear.cpp morrell.cpp provenance.cpp summary.cpp
          study.cpp
  PUBLIC mw::contact mw::integrate mw::neighbor mw::parallel mw::geometry mw::liner mw::io
         mw::output mw::charge mw::wear mw::surrogate fmt::fmt MPI::MPI_CXX
  PRIVATE mw::version tomlplusplus::tomlplusplus)
