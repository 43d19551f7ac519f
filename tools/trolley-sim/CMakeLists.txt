# trolley-sim: the simulated trolley. model/ is the library trolley::sim (scenario, track truth,
# motion, sensor models, NMEA encoding, event generator, calibration, truth CSV, log synthesis);
# devices/ (SIM-DEVICES helper) plays the events on real interfaces.
file(GLOB _sim_model_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/model/*.cpp)
trolley_library(sim SOURCES ${_sim_model_sources}
  DEPS trolley::geometry trolley::log trolley::timing PkgConfig::TOMLPP GeographicLib::GeographicLib)
