#pragma once
// gtest checks on meshes shared by the mesher tests.
#include <gtest/gtest.h>

#include <string>

#include "mesh/mesh.h"

namespace sdfkit::test {

/// Non-empty, closed, 2-manifold, consistently and outward oriented (positive volume).
inline void expectClosedManifoldOutward(const mesh::Mesh& m, const std::string& what) {
  mesh::Topology t = mesh::analyzeTopology(m);
  EXPECT_GT(m.triangleCount(), 0u) << what;
  EXPECT_EQ(t.boundaryEdges, 0u) << what;
  EXPECT_EQ(t.nonManifoldEdges, 0u) << what;
  EXPECT_EQ(t.nonManifoldVertices, 0u) << what;
  EXPECT_EQ(t.misorientedEdges, 0u) << what;
  EXPECT_GT(t.signedVolume, 0.0) << what;
}

}  // namespace sdfkit::test
