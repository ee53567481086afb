# A room is one part of the architecture (docs/architecture.md): a library, or an executable,
# whose link dependencies are exactly the rooms its files may include. tests/unit/rooms_test.cpp
# checks every include of common/, master/ and worker/ against the table this writes.
#
#   dca_room(<target> [EXECUTABLE | INTERFACE]
#            FILES <sources, and the headers that have no source of their own>
#            ROOMS <the rooms it may include> [LIBRARIES <external libraries>])
#
# A source's header of the same name belongs to the room without being listed.
function(dca_room target)
  cmake_parse_arguments(PARSE_ARGV 1 ROOM "EXECUTABLE;INTERFACE" "" "FILES;ROOMS;LIBRARIES")
  set(sources ${ROOM_FILES})
  list(FILTER sources INCLUDE REGEX "\\.cpp$")
  if(ROOM_EXECUTABLE)
    add_executable(${target} ${sources})
    target_link_libraries(${target} PRIVATE ${ROOM_ROOMS} ${ROOM_LIBRARIES})
  elseif(ROOM_INTERFACE)
    add_library(${target} INTERFACE)
    target_link_libraries(${target} INTERFACE ${ROOM_ROOMS} ${ROOM_LIBRARIES})
  else()
    add_library(${target} ${sources})
    target_link_libraries(${target} PUBLIC ${ROOM_ROOMS} ${ROOM_LIBRARIES})
  endif()

  set(files "")
  foreach(file IN LISTS ROOM_FILES)
    file(RELATIVE_PATH path "${PROJECT_SOURCE_DIR}" "${CMAKE_CURRENT_SOURCE_DIR}/${file}")
    list(APPEND files "${path}")
    string(REGEX REPLACE "\\.cpp$" ".h" header "${file}")
    if(NOT header STREQUAL file AND EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${header}")
      file(RELATIVE_PATH path "${PROJECT_SOURCE_DIR}" "${CMAKE_CURRENT_SOURCE_DIR}/${header}")
      list(APPEND files "${path}")
    endif()
  endforeach()
  list(JOIN files " " files)
  list(JOIN ROOM_ROOMS " " rooms)
  set_property(GLOBAL APPEND PROPERTY DCA_ROOMS "${target}: ${files} | ${rooms}")
endfunction()

# Writes the rooms, one line each: "<room>: <files> | <rooms it may include>".
function(dca_write_rooms path)
  get_property(lines GLOBAL PROPERTY DCA_ROOMS)
  list(JOIN lines "\n" text)
  file(WRITE "${path}" "${text}\n")
endfunction()
