# Install the gtc C++ package from a build tree, build examples/cpp as a
# separate project against it with find_package(gtc), and run the example.
set(work ${GTC_BUILD_DIR}/consumer)
file(REMOVE_RECURSE ${work})
execute_process(COMMAND ${CMAKE_COMMAND} --install ${GTC_BUILD_DIR} --component gtc_cpp
                        --prefix ${work}/prefix
                COMMAND_ERROR_IS_FATAL ANY)
execute_process(COMMAND ${CMAKE_COMMAND} -S ${GTC_SOURCE_DIR}/examples/cpp -B ${work}/build
                        -DCMAKE_BUILD_TYPE=Release
                        "-DCMAKE_PREFIX_PATH=${work}/prefix;${GTC_PREFIX_PATH}"
                COMMAND_ERROR_IS_FATAL ANY)
execute_process(COMMAND ${CMAKE_COMMAND} --build ${work}/build COMMAND_ERROR_IS_FATAL ANY)
execute_process(COMMAND ${work}/build/tracking_loop ${GTC_URDF} --seconds 0.5 --no-sleep
                OUTPUT_VARIABLE out COMMAND_ERROR_IS_FATAL ANY)
message(STATUS "${out}")
if(NOT out MATCHES "max \\|q_err\\|")
  message(FATAL_ERROR "the example printed no tracking summary")
endif()
