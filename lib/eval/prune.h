#pragma once
// Region pruning of a program (Lipschitz pruning in the spirit of Barbier et al. 2025 and
// interval tape simplification as in libfive/fidget): over a box, a union child that is
// provably farther than another everywhere in the box is dropped, a smooth union whose
// operands differ by more than k everywhere becomes the winner alone, and instructions whose
// results are no longer needed are removed. Inside the box the pruned program returns exactly
// the same values and materials as the original.
#include <array>
#include <cstddef>
#include <memory>
#include <vector>

#include "core/math.h"
#include "eval/interval.h"
#include "eval/program.h"

namespace sdfkit::eval {

struct PruneStats {
  size_t instructionsBefore = 0;
  size_t instructionsAfter = 0;
};

/// The program specialised to `boxWS`. Returns a copy of `program` when the bounds walker does
/// not know every op (LocalBounds::complete() is false).
Program pruneForBox(const Program& program, LocalBounds& bounds, const Aabb& boxWS, PruneStats* stats = nullptr);

}  // namespace sdfkit::eval

namespace sdfkit::eval {

/// Pruned programs for many 8^3 leaves of a grid (index-space origins, voxel size h), built
/// through 128^3 and 32^3 blocks so each leaf prunes a short program. Each leaf's program is
/// exact over the leaf's voxel box grown by `marginVoxels`. Programs of 24 instructions or
/// fewer are not pruned (forLeaf returns the original).
class LeafPrograms {
 public:
  LeafPrograms(const Program& program, const std::vector<std::array<int, 3>>& leafOrigins, double h, int marginVoxels);
  const Program& forLeaf(size_t i) const { return pruned_[i] ? *pruned_[i] : program_; }
  double meanInstructions() const { return meanInstructions_; }

 private:
  const Program& program_;
  std::vector<std::unique_ptr<Program>> pruned_;
  double meanInstructions_ = 0.0;
};

}  // namespace sdfkit::eval
