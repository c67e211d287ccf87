# Helpers shared by every folder: one for libraries, one for tests, one for programs.

# Warnings, linked PRIVATE into every facework target so they stay ours.
add_library(facework_warnings INTERFACE)
target_compile_options(facework_warnings INTERFACE
  $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wpedantic -Wshadow=local -Wnon-virtual-dtor
                                 -Wold-style-cast -Wcast-align -Woverloaded-virtual>)
if(FACEWORK_WERROR)
  target_compile_options(facework_warnings INTERFACE $<$<CXX_COMPILER_ID:GNU,Clang>:-Werror>)
endif()

# facework_add_library(<folder> SOURCES ... [PUBLIC_DEPS ...] [PRIVATE_DEPS ...])
# builds facework_<folder>, aliased facework::<folder>; headers are included as "<folder>/x.h".
function(facework_add_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(facework_${name} STATIC ${ARG_SOURCES})
  add_library(facework::${name} ALIAS facework_${name})
  target_include_directories(facework_${name} PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}> $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}>)
  target_link_libraries(facework_${name}
    PUBLIC ${ARG_PUBLIC_DEPS}
    PRIVATE ${ARG_PRIVATE_DEPS} $<BUILD_INTERFACE:facework_warnings>)
endfunction()

# facework_add_program(<target> SOURCES ... DEPS ...) for the CLI and bench/ programs.
function(facework_add_program name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} $<BUILD_INTERFACE:facework_warnings>)
endfunction()

# facework_add_test(<module> <name> DEPS ... [LABELS ...]) builds tests/<module>/<name>_test.cc
# into one executable, registered with CTest as "<module>/<name>".
function(facework_add_test module name)
  cmake_parse_arguments(ARG "" "TIMEOUT" "DEPS;LABELS" ${ARGN})
  set(target test_${module}_${name})
  add_executable(${target} ${name}_test.cc)
  target_link_libraries(${target} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gtest_main
                        $<BUILD_INTERFACE:facework_warnings>)
  target_compile_definitions(${target} PRIVATE
    FACEWORK_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    FACEWORK_SHARED_DATA_DIR="${FACEWORK_SHARED_DATA_DIR}")
  add_test(NAME ${module}/${name} COMMAND ${target} --gtest_color=no)
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 600)
  endif()
  set_tests_properties(${module}/${name} PROPERTIES TIMEOUT ${ARG_TIMEOUT}
                       LABELS "${module};${ARG_LABELS}")
endfunction()
