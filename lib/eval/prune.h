#pragma once
// Region pruning of a program (Lipschitz pruning in the spirit of Barbier et al. 2025 and
// interval tape simplification as in libfive/fidget): over a box, a union child that is
// provably farther than another everywhere in the box is dropped, a smooth union whose
// operands differ by more than k everywhere becomes the winner alone, and instructions whose
// results are no longer needed are removed. Inside the box the pruned program returns exactly
// the same values and materials as the original.
#include <cstddef>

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
