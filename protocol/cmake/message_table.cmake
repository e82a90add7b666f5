# Writes the message table of the wire layer (OBM_MESSAGE_TYPES) from the
# schema, so that a new message type is its struct in obm_messages.lcm and
# the code that sends and answers it, nothing else.
#   cmake -DSCHEMA=obm_messages.lcm -DOUTPUT=obm_message_table.hpp -P message_table.cmake
# Each struct but header_t becomes
#   X(kSetupRequest, setup_request_t, "setup request", "header_t header; int32_t overlap_count; ...;")
# with its fields exactly as declared (comments dropped, spaces collapsed).
file(READ ${SCHEMA} text)
string(REGEX REPLACE "//[^\n]*" "" text "${text}")
# A semicolon separates CMake list items: the declarations end in "@" here.
string(REPLACE ";" "@" text "${text}")
string(REGEX MATCHALL "struct[ \t\r\n]+[A-Za-z0-9_]+[ \t\r\n]*{[^}]*}" structs "${text}")
set(lines "")
set(includes "")
foreach(block IN LISTS structs)
  string(REGEX REPLACE "^struct[ \t\r\n]+([A-Za-z0-9_]+).*" "\\1" type "${block}")
  string(APPEND includes "#include \"obm_lcm/${type}.hpp\"\n")
  if(type STREQUAL "header_t")
    continue()
  endif()
  string(REGEX REPLACE "^[^{]*{([^}]*)}$" "\\1" body "${block}")
  string(REGEX REPLACE "[ \t\r\n]+" " " body "${body}")
  set(fields "")
  string(REGEX MATCHALL "[^@]+@" declarations "${body}")
  foreach(declaration IN LISTS declarations)
    string(STRIP "${declaration}" declaration)
    string(REGEX REPLACE " *\\[ *" "[" declaration "${declaration}")
    string(REGEX REPLACE " *\\] *@" "]@" declaration "${declaration}")
    string(REGEX REPLACE " *@$" ";" declaration "${declaration}")
    if(fields STREQUAL "")
      set(fields "${declaration}")
    else()
      set(fields "${fields} ${declaration}")
    endif()
  endforeach()
  # hello_t -> kHello and "hello"; setup_request_t -> kSetupRequest and "setup request"
  string(REGEX REPLACE "_t$" "" stem "${type}")
  string(REPLACE "_" ";" words "${stem}")
  set(kind "k")
  set(name "")
  foreach(word IN LISTS words)
    string(SUBSTRING "${word}" 0 1 first)
    string(SUBSTRING "${word}" 1 -1 rest)
    string(TOUPPER "${first}" first)
    string(APPEND kind "${first}${rest}")
    if(name STREQUAL "")
      set(name "${word}")
    else()
      string(APPEND name " ${word}")
    endif()
  endforeach()
  string(APPEND lines "  X(${kind}, ${type}, \"${name}\", \"${fields}\") \\\n")
endforeach()
file(WRITE ${OUTPUT}.tmp
  "// Generated from obm_messages.lcm by protocol/cmake/message_table.cmake: do not edit.\n"
  "#pragma once\n"
  "${includes}\n"
  "#define OBM_MESSAGE_TYPES(X) \\\n${lines}\n")
file(COPY_FILE ${OUTPUT}.tmp ${OUTPUT} ONLY_IF_DIFFERENT)
file(REMOVE ${OUTPUT}.tmp)
