# trolley::products — epochs.csv / track.csv tables, summary, report.html.
# The charting library (uPlot, MIT) comes from the npm registry: package.json and
# package-lock.json in report/ are installed with `npm ci` into <build>/report-assets at build time
# and inlined into every report by trolley-process.
set(_assets ${PROJECT_BINARY_DIR}/report-assets)
set(_uplot ${_assets}/node_modules/uplot/dist/uPlot.iife.min.js)
find_program(NPM_EXECUTABLE npm)
if(NPM_EXECUTABLE)
  add_custom_command(OUTPUT ${_uplot}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${_assets}
    COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/report/package.json
            ${CMAKE_CURRENT_SOURCE_DIR}/report/package-lock.json ${_assets}/
    COMMAND ${NPM_EXECUTABLE} ci --prefix ${_assets} --no-audit --no-fund --loglevel=error
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/report/package.json ${CMAKE_CURRENT_SOURCE_DIR}/report/package-lock.json
    COMMENT "npm ci: report charting library (uplot)")
  add_custom_target(trolley_report_assets ALL DEPENDS ${_uplot})
  install(FILES ${_assets}/node_modules/uplot/dist/uPlot.iife.min.js
                ${_assets}/node_modules/uplot/dist/uPlot.min.css
                ${_assets}/node_modules/uplot/LICENSE
          DESTINATION ${CMAKE_INSTALL_DATADIR}/trolley/report OPTIONAL)
else()
  message(WARNING "npm not found: report.html needs TROLLEY_REPORT_ASSETS at run time")
endif()
trolley_library(products SOURCES table.cpp report.cpp wave_fit.cpp DEPS nlohmann_json::nlohmann_json Eigen3::Eigen)
target_compile_definitions(trolley_products PRIVATE
  TROLLEY_REPORT_ASSETS_BUILD="${_assets}/node_modules/uplot/dist"
  TROLLEY_REPORT_ASSETS_INSTALL="${CMAKE_INSTALL_FULL_DATADIR}/trolley/report")
if(TARGET trolley_report_assets)
  add_dependencies(trolley_products trolley_report_assets)
endif()
