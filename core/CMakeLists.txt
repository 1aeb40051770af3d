# core/: what every layer shares (Config, Rng, bytes, json, the Domain interface). Depends on nothing.
add_library(tp_core STATIC config.cpp memory_limit.cpp sealed.cpp npz.cpp npz_reader.cpp)
find_package(ZLIB REQUIRED)  # inflating numpy.savez_compressed archives
target_link_libraries(tp_core PUBLIC Threads::Threads PRIVATE ZLIB::ZLIB)
