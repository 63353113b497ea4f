# proto/: the wire schema of the coordinator, the workers and the CLI.
# galimo_proto: the generated classes; galimo_wire: framing and validation of every message.

protobuf_generate_cpp(galimo_proto_sources galimo_proto_headers galimo.proto)
add_library(galimo_proto STATIC ${galimo_proto_sources} ${galimo_proto_headers})
# Generated headers are included as "proto/galimo.pb.h" (include root = the build tree's parent).
target_include_directories(galimo_proto PUBLIC ${CMAKE_CURRENT_BINARY_DIR}/..)
target_link_libraries(galimo_proto PUBLIC protobuf::libprotobuf)
target_compile_features(galimo_proto PUBLIC cxx_std_20)
galimo_record_target(galimo_proto ${CMAKE_CURRENT_SOURCE_DIR} "galimo.pb.h" "")

galimo_add_library(galimo_wire
  SOURCES wire.cpp endpoint_file.cpp curve_keys.cpp key_value_file.cpp
  DEPS galimo_proto galimo_common galimo_params galimo_evaluation cppzmq PkgConfig::ZMQ)
