# engine/: domains and their physics. Knows nothing of learners, Lua or the store.
add_library(tp_core STATIC core/config.cpp)
target_link_libraries(tp_core PUBLIC Threads::Threads)

# Each domain folder defines its own library (tp_tank, tp_arm) and adds itself to tp_engine.
foreach(domain tank arm)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${domain}/CMakeLists.txt)
    add_subdirectory(${domain})
  endif()
endforeach()

add_library(tp_engine STATIC registry.cpp)
target_link_libraries(tp_engine PUBLIC tp_core)
foreach(lib tp_tank tp_arm)
  if(TARGET ${lib})
    target_link_libraries(tp_engine PUBLIC ${lib})
  endif()
endforeach()
