# engine/tank/: the tank capture-the-flag domain (Box2D geometry, rule-based controllers, Cairo render).
set(TANK_DEFAULT_MAP ${TP_SOURCE_DIR}/data/maps/blocks_1v1.map)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${TANK_DEFAULT_MAP})
file(READ ${TANK_DEFAULT_MAP} TANK_DEFAULT_MAP_TEXT)
configure_file(tank_default_map.h.in ${CMAKE_CURRENT_BINARY_DIR}/generated/engine/tank/tank_default_map.h @ONLY)

add_library(tp_tank STATIC
  tank_model.cpp
  tank_geometry.cpp
  tank_domain.cpp
  tank_step.cpp
  tank_observation.cpp
  tank_controllers.cpp
  tank_render.cpp
)
target_include_directories(tp_tank PUBLIC ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(tp_tank PUBLIC tp_core box2d::box2d PkgConfig::CAIRO mvec m)

