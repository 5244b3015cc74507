# Builds a generated mmgen solver as a static and a shared library, and the
# closed-loop example (closed_loop.c) against each of them.
#
#   cmake -S examples -B build                       # ../generated/mm_N4_n3_q7_z7
#   cmake -S examples -B build -DMMGEN_SOLVER_DIR=/abs/path/out/mm_N2_n2_q1_z1
#   cmake --build build
#   mmgen export-params -o paper.txt && build/closed_loop paper.txt
#
# In a project of your own, copy the block between the two "solver" markers
# (set MMGEN_SOLVER_DIR first) and link your program to mmgen::solver (static)
# or mmgen::solver_shared.  Every .c file in the folder is part of the solver.
cmake_minimum_required(VERSION 3.13)
project(mmgen_closed_loop LANGUAGES C)

set(MMGEN_SOLVER_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../generated/mm_N4_n3_q7_z7"
    CACHE PATH "folder of the generated solver (mmgen writes OUTPUT/<solver name>/)")

# ---- solver: begin
get_filename_component(MMGEN_SOLVER_DIR "${MMGEN_SOLVER_DIR}" ABSOLUTE)
# The solver's name is its folder's name; its macros are the name in upper case.
get_filename_component(MMGEN_SOLVER "${MMGEN_SOLVER_DIR}" NAME)
string(TOUPPER "${MMGEN_SOLVER}" MMGEN_SOLVER_MACROS)
file(GLOB MMGEN_SOLVER_SOURCES CONFIGURE_DEPENDS "${MMGEN_SOLVER_DIR}/*.c")
if(NOT MMGEN_SOLVER_SOURCES)
  message(FATAL_ERROR "no generated C sources in ${MMGEN_SOLVER_DIR}: run "
          "'mmgen --links 3 --robots 4 --no-compile' in the repository root, "
          "or set MMGEN_SOLVER_DIR to a folder mmgen wrote")
endif()
list(SORT MMGEN_SOLVER_SOURCES)
find_library(MMGEN_MATH_LIBRARY m)

add_library(mmgen_solver STATIC ${MMGEN_SOLVER_SOURCES})
add_library(mmgen_solver_shared SHARED ${MMGEN_SOLVER_SOURCES})
foreach(target mmgen_solver mmgen_solver_shared)
  target_include_directories(${target} PUBLIC "${MMGEN_SOLVER_DIR}")
  set_target_properties(${target} PROPERTIES
    OUTPUT_NAME "${MMGEN_SOLVER}"
    C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF
    POSITION_INDEPENDENT_CODE ON)
  if(MMGEN_MATH_LIBRARY)
    target_link_libraries(${target} PUBLIC "${MMGEN_MATH_LIBRARY}")
  endif()
  if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic)
  endif()
endforeach()
add_library(mmgen::solver ALIAS mmgen_solver)
add_library(mmgen::solver_shared ALIAS mmgen_solver_shared)
# ---- solver: end

foreach(variant IN ITEMS static shared)
  if(variant STREQUAL "static")
    set(program closed_loop)
    set(library mmgen::solver)
  else()
    set(program closed_loop_shared)
    set(library mmgen::solver_shared)
  endif()
  add_executable(${program} closed_loop.c)
  target_compile_definitions(${program} PRIVATE
    SOLVER=${MMGEN_SOLVER} SOLVER_MACROS=${MMGEN_SOLVER_MACROS})
  target_link_libraries(${program} PRIVATE ${library})
  set_target_properties(${program} PROPERTIES
    C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
  if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(${program} PRIVATE -Wall -Wextra -Wpedantic)
  endif()
endforeach()

# The sampled-data loop (fixed rate, saturation, seeded noise, delay) on the static library.
add_executable(sampled_loop sampled_loop.c)
target_compile_definitions(sampled_loop PRIVATE
  SOLVER=${MMGEN_SOLVER} SOLVER_MACROS=${MMGEN_SOLVER_MACROS})
target_link_libraries(sampled_loop PRIVATE mmgen::solver)
set_target_properties(sampled_loop PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(sampled_loop PRIVATE -Wall -Wextra -Wpedantic)
endif()
