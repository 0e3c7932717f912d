# One target per concern; dependencies run one way:
#   core <- sdf <- eval <- grid <- mesh <- io <- validate
# OpenVDB types appear only in grid/ and mesh/vdb_*.cpp; tinygltf and OpenMesh only in io/;
# CGAL only in validate/*.cpp.

add_library(sdfkit_core STATIC
  core/atomic_file.cpp core/error.cpp core/process.cpp)
target_include_directories(sdfkit_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sdfkit_core PUBLIC glm::glm)

add_library(sdfkit_sdf STATIC sdf/node.cpp sdf/scene_json.cpp)
target_link_libraries(sdfkit_sdf PUBLIC sdfkit_core PRIVATE nlohmann_json::nlohmann_json)

add_library(sdfkit_eval STATIC eval/compile.cpp eval/program.cpp)
target_link_libraries(sdfkit_eval PUBLIC sdfkit_sdf)

add_library(sdfkit_grid STATIC grid/sample.cpp grid/vdb_file.cpp)
target_link_libraries(sdfkit_grid PUBLIC sdfkit_eval PRIVATE OpenVDB::openvdb TBB::tbb)

add_library(sdfkit_mesh STATIC mesh/mesh.cpp mesh/vdb_mesher.cpp)
target_link_libraries(sdfkit_mesh PUBLIC sdfkit_grid PRIVATE OpenVDB::openvdb TBB::tbb)

add_library(sdfkit_io STATIC io/mesh_file.cpp io/gltf.cpp io/openmesh_io.cpp)
target_link_libraries(sdfkit_io PUBLIC sdfkit_mesh
  PRIVATE TinyGLTF::TinyGLTF OpenMeshCore OpenMeshTools nlohmann_json::nlohmann_json)

# validate <- io. CGAL stays private: only validate/*.cpp see its headers (two of them).
add_library(sdfkit_validate STATIC validate/validate.cpp validate/mesh_distance.cpp validate/topology.cpp)
target_link_libraries(sdfkit_validate PUBLIC sdfkit_io PRIVATE CGAL::CGAL TBB::tbb)
