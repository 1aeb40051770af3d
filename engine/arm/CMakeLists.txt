# engine/arm/: pick-and-place, slide and reach on Bullet (tp_arm).
set(TP_ARM_DATA ${TP_SOURCE_DIR}/data/arm)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
             ${TP_ARM_DATA}/pickplace.model ${TP_ARM_DATA}/slide.model
             ${TP_ARM_DATA}/reach.model)
file(READ ${TP_ARM_DATA}/pickplace.model TP_PICKPLACE_MODEL)
file(READ ${TP_ARM_DATA}/slide.model TP_SLIDE_MODEL)
file(READ ${TP_ARM_DATA}/reach.model TP_REACH_MODEL)
configure_file(arm_model_data.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/arm_model_data.cpp @ONLY)

add_library(tp_arm STATIC
  arm_model.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/arm_model_data.cpp
  arm_world.cpp
  slot_world.cpp
  arm_demonstrators.cpp
  arm_domain.cpp
  arm_render.cpp)
target_include_directories(tp_arm SYSTEM PUBLIC ${BULLET_INCLUDE_DIRS})
target_link_libraries(tp_arm PUBLIC tp_core ${BULLET_LIBRARIES} PkgConfig::CAIRO)
