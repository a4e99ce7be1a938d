mocap_add_test(live live_server SOURCES live_server_test.cc DEPS mocap::live)
mocap_add_test(live coverage SOURCES coverage_test.cc DEPS mocap::live)
mocap_add_test(live job SOURCES job_test.cc DEPS mocap::live)
mocap_add_test(live live_station SOURCES live_station_test.cc DEPS mocap::live mocap::simulators)

# The page and the server from outside, with Node.js (NodeSource's or
# Debian's nodejs): the page's own unit tests, the server under bad clients
# (Node's WebSocket and raw sockets), and the console in headless Chromium
# (puppeteer-core from apps/live/node_modules). Exit 77 = skipped (no node,
# no chromium, or node_modules not installed: run bash scripts/setup.sh).
find_program(MOCAP_NODE node)
if(MOCAP_NODE)
  set(_web ${CMAKE_SOURCE_DIR}/apps/live/web)
  add_test(NAME live.web_unit COMMAND ${MOCAP_NODE} --test ${_web}/test/)
  set_tests_properties(live.web_unit PROPERTIES LABELS "live;node" SKIP_RETURN_CODE 77)
  # Both run `mocap live` for real: the server under bad clients, and the
  # browser flow (the simulator filmed in real time for about a minute).
  # Not under the sanitizers: Debian's civetweb gives its workers 100 KB
  # stacks, which its own handshake printf overflows with AddressSanitizer's
  # larger frames (tests/live/live_server_test.cc covers the server there).
  if(NOT MOCAP_SANITIZE)
    add_test(NAME live.server_clients
      COMMAND ${MOCAP_NODE} --experimental-websocket
        ${CMAKE_CURRENT_SOURCE_DIR}/server_clients_test.mjs $<TARGET_FILE:mocap>)
    add_test(NAME live.console_browser
      COMMAND ${MOCAP_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/console_browser_test.mjs $<TARGET_FILE:mocap>)
    set_tests_properties(live.server_clients live.console_browser PROPERTIES
      LABELS "live;node;browser" SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)
    # Rigid bodies in the console: the props scene's drones, and a body
    # defined from a picked L-frame marker and removed again.
    add_test(NAME live.rigid_bodies_browser
      COMMAND ${MOCAP_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/rigid_bodies_browser_test.mjs $<TARGET_FILE:mocap>)
    set_tests_properties(live.rigid_bodies_browser PROPERTIES
      LABELS "live;node;browser" SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)
  endif()
else()
  message(STATUS "node not found: the live console's page and browser tests are skipped")
endif()

# The real-time streams: encodings and outputs in-process (stream_test.cc),
# then real independent clients: pyzmq and liblo's oscdump reading what
# stream_publisher sends (stream_clients_test.py). Debian's python3 is the
# one with python3-zmq; exit 77 = skipped (no pyzmq or no oscdump).
find_package(cppzmq REQUIRED)
mocap_add_test(live stream SOURCES stream_test.cc DEPS mocap::live_streams PkgConfig::LIBLO cppzmq)
add_executable(live_stream_publisher stream_publisher.cc)
target_link_libraries(live_stream_publisher PRIVATE mocap::live_streams CLI11::CLI11)
target_compile_options(live_stream_publisher PRIVATE ${MOCAP_WARNING_FLAGS})
find_program(MOCAP_SYSTEM_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(MOCAP_SYSTEM_PYTHON3)
  add_test(NAME live.stream_clients
    COMMAND ${MOCAP_SYSTEM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/stream_clients_test.py
      $<TARGET_FILE:live_stream_publisher>)
  set_tests_properties(live.stream_clients PROPERTIES
    LABELS "live;python" SKIP_RETURN_CODE 77 TIMEOUT 300)
  # The same clients against `mocap live` on the simulator's drones: poses
  # against the truth, every frame set, and bad clients beside a take. Not
  # under the sanitizers (civetweb's small stacks, as above).
  if(NOT MOCAP_SANITIZE)
    add_test(NAME live.stream_ws
      COMMAND ${MOCAP_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/stream_ws_test.mjs $<TARGET_FILE:mocap>)
    set_tests_properties(live.stream_ws PROPERTIES
      LABELS "live;node" SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)
    add_test(NAME live.stream_live
      COMMAND ${MOCAP_SYSTEM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/stream_live_test.py
        $<TARGET_FILE:mocap>)
    set_tests_properties(live.stream_live PROPERTIES
      LABELS "live;python" SKIP_RETURN_CODE 77 TIMEOUT 600 RUN_SERIAL TRUE)
  endif()
else()
  message(STATUS "/usr/bin/python3 not found: live.stream_clients is skipped")
endif()
