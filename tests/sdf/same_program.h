#pragma once
// Test helper: two scenes compile to the same program (instructions field by field, parameters
// bit for bit, the same node count, Lipschitz constant and exactness).
#include <gtest/gtest.h>

#include <cstring>

#include "eval/program.h"
#include "sdf/scene.h"

namespace sdfkit::test {

inline void expectSameProgram(const sdf::Scene& a, const sdf::Scene& b) {
  eval::Program pa = eval::compile(a), pb = eval::compile(b);
  ASSERT_EQ(pa.code().size(), pb.code().size());
  for (size_t i = 0; i < pa.code().size(); ++i) {
    const eval::Instr &x = pa.code()[i], &y = pb.code()[i];
    EXPECT_TRUE(x.op == y.op && x.dst == y.dst && x.a == y.a && x.b == y.b && x.param == y.param &&
                x.material == y.material)
        << "instruction " << i;
  }
  ASSERT_EQ(pa.params().size(), pb.params().size());
  EXPECT_EQ(std::memcmp(pa.params().data(), pb.params().data(), pa.params().size() * sizeof(double)), 0);
  EXPECT_EQ(pa.nodeCount(), pb.nodeCount());
  EXPECT_EQ(pa.lipschitz(), pb.lipschitz());
  EXPECT_EQ(pa.exact(), pb.exact());
}

inline void expectSameMaterials(const sdf::Scene& a, const sdf::Scene& b) {
  ASSERT_EQ(a.materials.size(), b.materials.size());
  for (size_t i = 0; i < a.materials.size(); ++i) {
    EXPECT_EQ(a.materials[i].name, b.materials[i].name);
    EXPECT_EQ(a.materials[i].baseColor, b.materials[i].baseColor) << a.materials[i].name;
    EXPECT_EQ(a.materials[i].metallic, b.materials[i].metallic) << a.materials[i].name;
    EXPECT_EQ(a.materials[i].roughness, b.materials[i].roughness) << a.materials[i].name;
  }
}

/// Same tree (operator==), materials, bounds, camera and program.
inline void expectSameScene(const sdf::Scene& a, const sdf::Scene& b) {
  EXPECT_TRUE(a.root == b.root);
  expectSameMaterials(a, b);
  ASSERT_EQ(a.bounds.has_value(), b.bounds.has_value());
  if (a.bounds) {
    EXPECT_EQ(a.bounds->min, b.bounds->min);
    EXPECT_EQ(a.bounds->max, b.bounds->max);
  }
  ASSERT_EQ(a.camera.has_value(), b.camera.has_value());
  if (a.camera) {
    EXPECT_EQ(a.camera->eye, b.camera->eye);
    EXPECT_EQ(a.camera->target, b.camera->target);
    EXPECT_EQ(a.camera->up, b.camera->up);
    EXPECT_EQ(a.camera->fovDegrees, b.camera->fovDegrees);
  }
  expectSameProgram(a, b);
}

}  // namespace sdfkit::test
