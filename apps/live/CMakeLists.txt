# The live console's library: the web server (civetweb, Debian
# libcivetweb-dev), the station behind it and its jobs. The page itself is
# in web/, its npm modules (three.js, puppeteer-core for the tests) in
# node_modules/ from package-lock.json (scripts/setup.sh runs npm ci).
# Debian's civetweb CMake package also names the civetweb server binary (a
# package of its own), so the library is found directly.
find_path(CIVETWEB_INCLUDE_DIR civetweb.h REQUIRED)
find_library(CIVETWEB_LIBRARY civetweb REQUIRED)
add_library(mocap_civetweb INTERFACE)
target_include_directories(mocap_civetweb SYSTEM INTERFACE ${CIVETWEB_INCLUDE_DIR})
target_link_libraries(mocap_civetweb INTERFACE ${CIVETWEB_LIBRARY})
# The real-time streams (stream.h): OSC over UDP with liblo (Debian
# liblo-dev, pkg-config only) and ZeroMQ with cppzmq (cppzmq-dev, libzmq3-dev).
pkg_check_modules(LIBLO REQUIRED IMPORTED_TARGET GLOBAL liblo)
find_package(cppzmq REQUIRED)
add_library(mocap_live STATIC
  src/live_server.cc
  src/coverage.cc
  src/job.cc
  src/frame_processor.cc
  src/live_station.cc
  src/station_session.cc
  src/station_commands.cc
  src/station_jobs.cc
  src/station_status.cc
  src/station_messages.cc
  src/station_rigid_bodies.cc
  src/stream_output.cc)
target_include_directories(mocap_live PUBLIC include PRIVATE src)
target_link_libraries(mocap_live PUBLIC mocap::core mocap::calib mocap::capture mocap::reconstruct
  nlohmann_json::nlohmann_json PRIVATE mocap_civetweb fmt::fmt opencv_core opencv_imgcodecs)
target_compile_options(mocap_live PRIVATE ${MOCAP_WARNING_FLAGS})
add_library(mocap::live ALIAS mocap_live)
# The OSC and ZeroMQ outputs in a library of their own: only what streams
# links liblo and libzmq (libzmq's libsodium, once loaded, leaves civetweb's
# small worker stacks too little under AddressSanitizer: live.live_server).
add_library(mocap_live_streams STATIC src/stream_osc.cc src/stream_zmq.cc)
target_include_directories(mocap_live_streams PRIVATE src)
target_link_libraries(mocap_live_streams PUBLIC mocap_live PRIVATE fmt::fmt nlohmann_json::nlohmann_json
  PkgConfig::LIBLO cppzmq)
target_compile_options(mocap_live_streams PRIVATE ${MOCAP_WARNING_FLAGS})
add_library(mocap::live_streams ALIAS mocap_live_streams)
set(MOCAP_LIVE_WEB_DIR "${CMAKE_CURRENT_SOURCE_DIR}/web" PARENT_SCOPE)
set(MOCAP_LIVE_VENDOR_DIR "${CMAKE_CURRENT_SOURCE_DIR}/node_modules" PARENT_SCOPE)
