# The Python module `formation` (pybind11): the package formation/ with its compiled part _core, laid out in
# the build tree as it is installed, so that PYTHONPATH=<build>/python imports it. Built when Python's
# development files and pybind11 are found (scripts/install-deps.sh installs them).
# Debian's python3-numpy and python3-pytest serve Debian's interpreter: prefer the first interpreter that
# imports NumPy (an interpreter of pyenv or conda may come first on PATH without it).
if(NOT DEFINED Python_EXECUTABLE)
  foreach(candidate /usr/bin/python3 python3)
    find_program(candidate_path ${candidate} NO_CACHE)
    if(candidate_path)
      execute_process(COMMAND ${candidate_path} -c "import numpy" RESULT_VARIABLE no_numpy OUTPUT_QUIET ERROR_QUIET)
      if(no_numpy EQUAL 0)
        set(Python_EXECUTABLE ${candidate_path})
        break()
      endif()
    endif()
    unset(candidate_path)
  endforeach()
endif()
find_package(Python 3.9 COMPONENTS Interpreter Development.Module)
if(Python_FOUND)
  find_package(pybind11 2.6 CONFIG QUIET)
endif()
if(NOT Python_FOUND OR NOT pybind11_FOUND)
  message(STATUS "formation: Python development files or pybind11 not found: the Python module is not built")
  return()
endif()
message(STATUS "formation: Python ${Python_VERSION}, pybind11 ${pybind11_VERSION}: building the Python module")

set(FORMATION_PYTHON_PACKAGE ${PROJECT_BINARY_DIR}/python/formation)
pybind11_add_module(formation_python MODULE NO_EXTRAS src/module.cpp src/building_blocks.cpp src/convert.cpp)
target_link_libraries(formation_python PRIVATE formation formation_io formation_report formation_warnings)
set_target_properties(formation_python PROPERTIES OUTPUT_NAME _core LIBRARY_OUTPUT_DIRECTORY ${FORMATION_PYTHON_PACKAGE})
set(FORMATION_PYTHON_FILES formation/__init__.py formation/__init__.pyi formation/py.typed)
foreach(file IN LISTS FORMATION_PYTHON_FILES)
  add_custom_command(TARGET formation_python POST_BUILD
                     COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/${file} ${FORMATION_PYTHON_PACKAGE}/)
endforeach()
# The copies are redone when a file changes, not only when the module is relinked.
add_custom_target(formation_python_files ALL
                  COMMAND ${CMAKE_COMMAND} -E make_directory ${FORMATION_PYTHON_PACKAGE}
                  COMMAND ${CMAKE_COMMAND} -E copy_if_different ${FORMATION_PYTHON_FILES} ${FORMATION_PYTHON_PACKAGE}/
                  WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
                  SOURCES ${FORMATION_PYTHON_FILES})

# Debian's interpreter looks in <prefix>/lib/python3.X/dist-packages for /usr/local (the default prefix);
# other builds of Python in site-packages.
if(Python_SITEARCH MATCHES "dist-packages")
  set(site dist-packages)
else()
  set(site site-packages)
endif()
set(FORMATION_PYTHON_INSTALL_DIR lib/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/${site} CACHE PATH
    "Where `cmake --install` puts the Python package formation/ (relative to the prefix)")
install(TARGETS formation_python LIBRARY DESTINATION ${FORMATION_PYTHON_INSTALL_DIR}/formation COMPONENT python)
install(FILES ${FORMATION_PYTHON_FILES} DESTINATION ${FORMATION_PYTHON_INSTALL_DIR}/formation COMPONENT python)

if(FORMATION_BUILD_TESTS)
  set(FORMATION_PYTHON_TEST_ENV
      PYTHONPATH=${PROJECT_BINARY_DIR}/python
      FORMATION_EXECUTABLE=$<TARGET_FILE:formation_cli>
      FORMATION_SOURCE_DIR=${PROJECT_SOURCE_DIR}
      MPLBACKEND=Agg)
  if(FORMATION_SANITIZE)
    # The interpreter is not instrumented: the sanitizers' runtimes must be loaded before it. Python's own
    # allocations live until exit, so leak detection is left to the C++ tests.
    execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libasan.so OUTPUT_VARIABLE asan OUTPUT_STRIP_TRAILING_WHITESPACE)
    execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libubsan.so OUTPUT_VARIABLE ubsan OUTPUT_STRIP_TRAILING_WHITESPACE)
    set(FORMATION_PYTHON_PRELOAD "${asan}:${ubsan}")
    list(APPEND FORMATION_PYTHON_TEST_ENV "LD_PRELOAD=${FORMATION_PYTHON_PRELOAD}"
         "ASAN_OPTIONS=detect_leaks=0:abort_on_error=1:quarantine_size_mb=16")
  endif()
  # The docs tests (tests/CMakeLists.txt) import the module too, under the same environment.
  set(FORMATION_PYTHON_TEST_ENV "${FORMATION_PYTHON_TEST_ENV}" PARENT_SCOPE)
  set(pytest ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider)
  add_test(NAME Python.Module COMMAND ${pytest} -m "not slow" ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  add_test(NAME Python.Slow COMMAND ${pytest} -m slow ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  set_tests_properties(Python.Module Python.Slow PROPERTIES ENVIRONMENT "${FORMATION_PYTHON_TEST_ENV}" TIMEOUT 900)
endif()

if(FORMATION_BUILD_TESTS)
  # The examples run as a user runs them (fewer noise levels and seeds), and draw their figures.
  set(examples ${PROJECT_SOURCE_DIR}/examples/python)
  set(figures ${CMAKE_CURRENT_BINARY_DIR}/example-figures)
  add_test(NAME Python.Examples
           COMMAND ${CMAKE_COMMAND} -E env ${FORMATION_PYTHON_TEST_ENV}
                   sh -c "rm -rf '${figures}' && '${Python_EXECUTABLE}' '${examples}/paper_figures.py' --out '${figures}' && '${Python_EXECUTABLE}' '${examples}/uwb_noise_sweep.py' --out '${figures}' --sigmas 0.05 0.3 --seeds 1 && test -s '${figures}/fig5_paths.png' && test -s '${figures}/fig8_formation_error.png' && test -s '${figures}/uwb_noise_sweep.png'")
  set_tests_properties(Python.Examples PROPERTIES TIMEOUT 900)
endif()

if(FORMATION_BUILD_TESTS)
  # The installed package imports and plans, from outside the build tree.
  add_test(NAME Python.Installed
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_installed.sh ${PROJECT_BINARY_DIR}
                   ${CMAKE_CURRENT_BINARY_DIR}/installed ${Python_EXECUTABLE} ${FORMATION_PYTHON_INSTALL_DIR})
  set_tests_properties(Python.Installed PROPERTIES
                       ENVIRONMENT "FORMATION_PYTHON_PRELOAD=${FORMATION_PYTHON_PRELOAD};ASAN_OPTIONS=detect_leaks=0:abort_on_error=1"
                       TIMEOUT 300)
endif()
