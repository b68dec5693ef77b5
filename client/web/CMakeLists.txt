# The browser client (client/web): its pages, the proto they parse at run time, and the libraries
# they use from npm (protobufjs, three), installed from package-lock.json (pinned, with integrity
# hashes) into <build>/web/npm and vendored into the site at <build>/share/marrt/web, where
# marrt-server finds it by default (--http-root). Nothing is fetched at run time. npm also brings
# playwright-core, which drives Debian's Chromium in the page's test.
find_program(MARRT_NPM npm)
if(NOT MARRT_NPM)
  message(WARNING "the browser client is not built: npm is missing (deploy/install-deps.sh installs it)")
  return()
endif()

set(npm_dir ${PROJECT_BINARY_DIR}/web/npm)
set(node_modules ${npm_dir}/node_modules)
set(npm_stamp ${node_modules}/.package-lock.json)
set(npm_files ${node_modules}/protobufjs/dist/protobuf.min.js ${node_modules}/protobufjs/LICENSE
    ${node_modules}/three/build/three.module.js ${node_modules}/three/build/three.core.js ${node_modules}/three/LICENSE
    ${node_modules}/three/examples/jsm/controls/OrbitControls.js)
add_custom_command(
  OUTPUT ${npm_stamp}
  BYPRODUCTS ${npm_files}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${npm_dir}
  COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/package.json ${CMAKE_CURRENT_SOURCE_DIR}/package-lock.json
          ${npm_dir}
  COMMAND ${MARRT_NPM} ci --prefix ${npm_dir} --ignore-scripts --no-audit --no-fund --loglevel=error
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/package.json ${CMAKE_CURRENT_SOURCE_DIR}/package-lock.json
  COMMENT "npm ci (client/web: protobufjs, three, playwright-core)")

set(site ${PROJECT_BINARY_DIR}/share/marrt/web)
# source -> destination under the site
set(vendored
    ${node_modules}/protobufjs/dist/protobuf.min.js vendor/protobuf.min.js
    ${node_modules}/protobufjs/LICENSE vendor/protobufjs.LICENSE
    ${node_modules}/three/build/three.module.js vendor/three/three.module.js
    ${node_modules}/three/build/three.core.js vendor/three/three.core.js
    ${node_modules}/three/LICENSE vendor/three/LICENSE
    ${node_modules}/three/examples/jsm/controls/OrbitControls.js vendor/three/OrbitControls.js)
file(GLOB page_files CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.html ${CMAKE_CURRENT_SOURCE_DIR}/*.mjs
     ${CMAKE_CURRENT_SOURCE_DIR}/*.css)
foreach(source ${page_files})
  get_filename_component(name ${source} NAME)
  list(APPEND vendored ${source} ${name})
endforeach()
list(APPEND vendored ${PROJECT_SOURCE_DIR}/proto/marrt/v1/marrt.proto proto/marrt/v1/marrt.proto)

set(site_files)
list(LENGTH vendored n)
math(EXPR last "${n} - 1")
foreach(i RANGE 0 ${last} 2)
  math(EXPR j "${i} + 1")
  list(GET vendored ${i} source)
  list(GET vendored ${j} destination)
  add_custom_command(
    OUTPUT ${site}/${destination}
    COMMAND ${CMAKE_COMMAND} -E copy ${source} ${site}/${destination}
    DEPENDS ${source} ${npm_stamp})
  list(APPEND site_files ${site}/${destination})
endforeach()
add_custom_target(marrt_web ALL DEPENDS ${site_files})

# The page in real headless Chromium with a fake camera fed from a rendered sequence (tests/);
# skipped with a message where Chromium is not installed.
if(MARRT_BUILD_TESTS AND TARGET marrt_python)
  add_test(NAME WebClient.Chromium
           COMMAND ${MARRT_PYTHON3} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  set_tests_properties(WebClient.Chromium PROPERTIES
      LABELS e2e TIMEOUT 600 SKIP_RETURN_CODE 77
      ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python:${PROJECT_SOURCE_DIR}/client/python/tests;MARRT_BIN=${PROJECT_BINARY_DIR}/bin;MARRT_NODE_MODULES=${node_modules}")
  add_dependencies(marrt_web marrt_python)
endif()
