# One target per concern; dependencies run one way:
#   core <- sdf <- eval <- grid <- mesh <- io <- validate
#                          grid <- render
#                  eval <- query (collision queries)
# OpenVDB types appear only in grid/, mesh/ and render/vdb_tracer.cpp; tinygltf only in io/;
# OpenMesh only in mesh/postprocess.cpp; CGAL only in validate/*.cpp and
# mesh/self_intersections.cpp (kernel predicates).

add_library(sdfkit_core STATIC
  core/atomic_file.cpp core/error.cpp core/process.cpp core/progress.cpp core/versions.cpp)
target_include_directories(sdfkit_core PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>
  $<INSTALL_INTERFACE:include> $<INSTALL_INTERFACE:include/sdfkit>)
target_link_libraries(sdfkit_core PUBLIC glm::glm)
target_compile_definitions(sdfkit_core PUBLIC SDFKIT_VERSION="${PROJECT_VERSION}")
# ThreadSanitizer builds: TBB's waits wrapped so that TSan sees how they end (core/tsan_tbb.cpp).
# The anchor makes every program that links sdfkit_core take the wrappers from the archive.
if(SDFKIT_SANITIZE MATCHES "thread")
  target_sources(sdfkit_core PRIVATE core/tsan_tbb.cpp)
  target_link_libraries(sdfkit_core PUBLIC TBB::tbb ${CMAKE_DL_LIBS})
  target_link_options(sdfkit_core INTERFACE "LINKER:--undefined=sdfkit_tsan_tbb_waits")
endif()

add_library(sdfkit_sdf STATIC sdf/node.cpp sdf/scene_json.cpp sdf/scene_write.cpp sdf/builder.cpp)
target_link_libraries(sdfkit_sdf PUBLIC sdfkit_core PRIVATE nlohmann_json::nlohmann_json)

add_library(sdfkit_eval STATIC eval/compile.cpp eval/program.cpp eval/prune.cpp eval/interval.cpp)
target_link_libraries(sdfkit_eval PUBLIC sdfkit_sdf PRIVATE TBB::tbb)
# The batch kernels: sqrt must not set errno (else every sqrt loop keeps a scalar call path and
# does not vectorise; IEEE sqrt is correctly rounded either way, so results are unchanged), and
# no floating-point contraction, so that every clone of the kernels (see program.cpp) rounds the same.
# interval.cpp evaluates the same op formulas (eval/formulas.h) pointwise: same flags, same bits.
set_source_files_properties(eval/program.cpp eval/interval.cpp PROPERTIES COMPILE_OPTIONS "-fno-math-errno;-fno-trapping-math;-ffp-contract=off")

add_library(sdfkit_grid STATIC grid/sample.cpp grid/vdb_file.cpp)
target_link_libraries(sdfkit_grid PUBLIC sdfkit_eval PRIVATE OpenVDB::openvdb TBB::tbb)

# The contour mesher (mesh/contour.h): contour.cpp is the driver and the only one of these files
# that includes OpenVDB; the passes and their helpers are described in mesh/contour_passes.h.
set(SDFKIT_CONTOUR_SOURCES
  mesh/contour.cpp mesh/cube_tables.cpp mesh/cell_topology.cpp mesh/leaf_scan.cpp mesh/hermite.cpp
  mesh/qef.cpp mesh/marching_cubes.cpp mesh/dual_contouring.cpp mesh/split_quads.cpp)
# The sampler's clip-to-bounds loop and the meshers' per-point loops: same reasoning (every file
# the mesher's arithmetic lives in, so that output bytes do not depend on how it is split).
set_source_files_properties(grid/sample.cpp ${SDFKIT_CONTOUR_SOURCES}
  PROPERTIES COMPILE_OPTIONS "-fno-math-errno;-fno-trapping-math;-ffp-contract=off")

# Self-intersection tests and their repair: CGAL's kernel predicates, in self_intersections.cpp only.
add_library(sdfkit_mesh STATIC mesh/mesh.cpp mesh/vdb_mesher.cpp ${SDFKIT_CONTOUR_SOURCES} mesh/postprocess.cpp
  mesh/self_intersections.cpp mesh/intersection_repair.cpp)
target_link_libraries(sdfkit_mesh PUBLIC sdfkit_grid PRIVATE OpenVDB::openvdb TBB::tbb OpenMeshCore OpenMeshTools CGAL::CGAL)

# meshoptimizer (Debian's libmeshoptimizer-dev): the EXT_meshopt_compression codecs of gltf.cpp.
# STL, PLY, OBJ and OFF by sdfkit itself (plain_*.cpp); OpenMesh stays in mesh/ for decimation.
add_library(sdfkit_io STATIC io/mesh_file.cpp io/gltf.cpp io/plain_io.cpp io/plain_writers.cpp io/plain_readers.cpp)
target_link_libraries(sdfkit_io PUBLIC sdfkit_mesh
  PRIVATE TinyGLTF::TinyGLTF meshoptimizer::meshoptimizer TBB::tbb nlohmann_json::nlohmann_json)
# tiny_gltf.h has no version macro; its CMake package (Debian's libtinygltf-dev) has the version.
set_source_files_properties(io/gltf.cpp PROPERTIES COMPILE_DEFINITIONS SDFKIT_TINYGLTF_VERSION="${TinyGLTF_VERSION}")

# Ray marching and level-set ray tracing; OpenVDB only in render/vdb_tracer.cpp.
# stb (Debian's libstb-dev) provides stb_image_write and stb_easy_font.
find_path(STB_INCLUDE_DIR stb_image_write.h PATH_SUFFIXES stb REQUIRED)
find_library(STB_LIBRARY stb REQUIRED)
# An imported target, so that the installed package can name it (its config finds libstb again).
add_library(sdfkit::stb UNKNOWN IMPORTED)
set_target_properties(sdfkit::stb PROPERTIES IMPORTED_LOCATION ${STB_LIBRARY})
add_library(sdfkit_render STATIC
  render/camera.cpp render/camera_path.cpp render/cones.cpp render/image.cpp render/reproject.cpp render/sdf_tracer.cpp render/shade.cpp
  render/vdb_tracer.cpp)
target_include_directories(sdfkit_render PRIVATE ${STB_INCLUDE_DIR})
target_link_libraries(sdfkit_render PUBLIC sdfkit_grid PRIVATE OpenVDB::openvdb TBB::tbb sdfkit::stb)
# Collision and physics queries (closest points, ray casts, sweeps, shape casts): eval only.
add_library(sdfkit_query STATIC query/query.cpp)
target_link_libraries(sdfkit_query PUBLIC sdfkit_eval PRIVATE TBB::tbb)
# validate <- io. CGAL stays private: only validate/*.cpp see its headers (two of them).
add_library(sdfkit_validate STATIC validate/validate.cpp validate/mesh_distance.cpp validate/topology.cpp)
target_link_libraries(sdfkit_validate PUBLIC sdfkit_io PRIVATE CGAL::CGAL TBB::tbb)

# The pipeline as library calls (scene -> level set -> mesh -> file, render, check); the
# command line is a thin layer over it.
add_library(sdfkit_fields STATIC fields/fields.cpp fields/mesh_sdf.cpp fields/mesh_to_level_set.cpp)
target_link_libraries(sdfkit_fields PUBLIC sdfkit_io PRIVATE OpenVDB::openvdb CGAL::CGAL TBB::tbb)

# The browser preview (pipeline/preview.cpp): pipeline/preview/viewer.js bundled with three.js
# (GLTFLoader, OrbitControls, MeshoptDecoder, RoomEnvironment) by esbuild, both from npm in the
# project-local .tools/ (scripts/install-deps.sh), at build time; the bundle is compiled into the
# library (preview_assets.cpp), so `sdfkit view` needs no network and no files at run time.
set(SDFKIT_TOOLS ${PROJECT_SOURCE_DIR}/.tools/node_modules)
set(_preview_bundle ${CMAKE_CURRENT_BINARY_DIR}/preview_bundle.js)
set(_preview_assets ${CMAKE_CURRENT_BINARY_DIR}/preview_assets.cpp)
if(EXISTS ${SDFKIT_TOOLS}/.bin/esbuild AND EXISTS ${SDFKIT_TOOLS}/three/package.json)
  add_custom_command(OUTPUT ${_preview_bundle}
    COMMAND ${CMAKE_COMMAND} -E env NODE_PATH=${SDFKIT_TOOLS} ${SDFKIT_TOOLS}/.bin/esbuild
            ${CMAKE_CURRENT_SOURCE_DIR}/pipeline/preview/viewer.js --bundle --minify --format=iife
            --legal-comments=eof --log-level=warning --outfile=${_preview_bundle}
    DEPENDS pipeline/preview/viewer.js ${SDFKIT_TOOLS}/three/package.json
    COMMENT "Bundling the browser preview with three.js (esbuild)")
  set(_preview_have 1)
else()
  message(WARNING "sdfkit: .tools/node_modules has no esbuild or three (run scripts/install-deps.sh); "
                  "`sdfkit view` and `mesh --preview` will report that they are not built in")
  file(WRITE ${_preview_bundle} "")
  set(_preview_have 0)
endif()
add_custom_command(OUTPUT ${_preview_assets}
  COMMAND ${CMAKE_COMMAND} -DIN=${_preview_bundle} -DOUT=${_preview_assets} -DHAVE=${_preview_have}
          -P ${PROJECT_SOURCE_DIR}/cmake/embed_preview.cmake
  DEPENDS ${_preview_bundle} ${PROJECT_SOURCE_DIR}/cmake/embed_preview.cmake)

add_library(sdfkit_pipeline STATIC pipeline/pipeline.cpp pipeline/tiles.cpp pipeline/training_set.cpp pipeline/report_json.cpp pipeline/render_job.cpp pipeline/render_sequence.cpp pipeline/check_job.cpp pipeline/resources.cpp pipeline/query_job.cpp
  pipeline/preview.cpp pipeline/thin_features.cpp ${_preview_assets})
target_link_libraries(sdfkit_pipeline PUBLIC sdfkit_io sdfkit_render sdfkit_validate sdfkit_fields sdfkit_query PRIVATE TBB::tbb nlohmann_json::nlohmann_json)

# sdfkit::sdfkit: every module. Per-module aliases sdfkit::<module>, the names the installed
# package exports (cmake/package.cmake).
add_library(sdfkit_all INTERFACE)
target_link_libraries(sdfkit_all INTERFACE sdfkit_pipeline)
set_target_properties(sdfkit_all PROPERTIES EXPORT_NAME sdfkit)
add_library(sdfkit::sdfkit ALIAS sdfkit_all)
set(SDFKIT_MODULES core sdf eval grid mesh io render validate fields query pipeline PARENT_SCOPE)
foreach(m core sdf eval grid mesh io render validate fields query pipeline)
  add_library(sdfkit::${m} ALIAS sdfkit_${m})
  set_target_properties(sdfkit_${m} PROPERTIES EXPORT_NAME ${m})
endforeach()
