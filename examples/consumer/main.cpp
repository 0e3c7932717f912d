// Meshes a small CSG scene with the installed sdfkit and writes it as glTF.
// Usage: consumer OUT.glb   (prints the mesh report; exit 1 when the mesh is not closed)
#include <sdfkit/sdfkit.h>

#include <cstdio>

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: consumer OUT.glb\n");
    return 2;
  }
  try {
    // The notes' first CSG example: a sphere cut by a box, bored through by a cylinder.
    using namespace sdfkit::sdf;
    Shape part = (sphere(1.0) & box({0.75, 0.75, 0.75})) - cylinder(0.5, 2.0);
    sdfkit::Scene scene = makeScene(part);
    sdfkit::MeshOptions options;
    options.resolution = 96;
    options.topology = true;
    sdfkit::MeshResult result = sdfkit::meshScene(scene, options);
    sdfkit::saveMesh(result.mesh, argv[1]);
    const sdfkit::mesh::Topology& t = *result.report.topology;
    std::printf("%zu triangles, closed=%d manifold=%d volume=%.4f\n", result.report.triangles, t.closed(), t.manifold(),
                t.signedVolume);
    return t.closed() && t.manifold() ? 0 : 1;
  } catch (const sdfkit::Error& e) {
    std::fprintf(stderr, "consumer: %s\n", e.what());
    return 2;
  }
}
