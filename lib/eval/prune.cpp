#include "core/parallel.h"
#include "eval/prune.h"

#include "eval/formulas.h"

#include <vector>

namespace sdfkit::eval {

namespace {

using formula::Prune;

/// Which operand of a prunable combinator is the result everywhere in the box: 1 (a), 2 (b) or
/// 0 (either), from the operands' intervals `t` and the formula's kPrune rule.
int winnerOf(Prune rule, const LocalBounds::OperandIntervals& t, const double* pr) {
  // A small slack keeps float evaluation of the original and the pruned program equal
  // even where the two operands tie to within rounding.
  const double e = 1e-6;
  switch (rule) {
    case Prune::Never: return 0;
    case Prune::Min: return t.aHi + e <= t.bLo ? 1 : (t.bHi + e < t.aLo ? 2 : 0);
    case Prune::Max: return t.aLo >= t.bHi + e ? 1 : (t.bLo > t.aHi + e ? 2 : 0);
    case Prune::Subtract: return t.aLo >= -t.bLo + e ? 1 : 0;
    case Prune::SmoothMin: return t.bLo - t.aHi >= pr[0] + e ? 1 : (t.aLo - t.bHi >= pr[0] + e ? 2 : 0);
    case Prune::SmoothMax: return t.aLo - t.bHi >= pr[0] + e ? 1 : (t.bLo - t.aHi >= pr[0] + e ? 2 : 0);
    case Prune::SmoothSubtract: return t.aLo + t.bLo >= pr[0] + e ? 1 : 0;
  }
  return 0;
}

/// How an instruction uses its registers: from its kind in visitOp, as the kernels use them
/// (program.cpp), with the binary formulas' kPrune rule.
enum class Flow : uint8_t {
  Primitive,   ///< value[dst] = f(point[a])
  Point,       ///< point[dst] = g(point[a])
  Value,       ///< value[dst] = g(value[dst])
  ValuePoint,  ///< value[dst] = g(value[dst], point[a])
  Binary,      ///< value[dst] = op(value[a], value[b])
};
struct Liveness {
  Flow flow;
  Prune prune;
};
struct LivenessOf {
  template <template <typename> class F> static constexpr Liveness primitive() {
    return {Flow::Primitive, Prune::Never};
  }
  template <template <typename> class F> static constexpr Liveness pointOp() { return {Flow::Point, Prune::Never}; }
  template <template <typename> class F> static constexpr Liveness axisOp() { return {Flow::Point, Prune::Never}; }
  template <template <typename> class F> static constexpr Liveness valueOp() { return {Flow::Value, Prune::Never}; }
  template <template <typename> class F> static constexpr Liveness valuePointOp() {
    return {Flow::ValuePoint, Prune::Never};
  }
  template <template <typename> class F> static constexpr Liveness select() { return binary<F>(); }
  template <template <typename> class F> static constexpr Liveness blend() { return binary<F>(); }
  template <template <typename> class F> static constexpr Liveness chamfer() { return binary<F>(); }
  template <template <typename> class F> static constexpr Liveness binary() {
    return {Flow::Binary, F<double>::kPrune};
  }
};

}  // namespace

Program pruneForBox(const Program& program, LocalBounds& bounds, const Aabb& boxWS, PruneStats* stats) {
  const auto& code = program.code();
  if (stats) stats->instructionsBefore = stats->instructionsAfter = code.size();
  if (!bounds.complete() || code.empty()) return program;
  const std::vector<LocalBounds::OperandIntervals> iv = bounds.boxOperands(boxWS);
  const double* params = program.params().data();
  std::vector<uint8_t> needV(size_t(program.valueRegisters()), 0), needP(size_t(program.pointRegisters()), 0);
  std::vector<Instr> out;
  out.reserve(code.size());
  needV[0] = 1;
  // Backward liveness over the register stack; combinators are in place (dst == a).
  for (size_t k = code.size(); k-- > 0;) {
    Instr in = code[k];
    const Liveness live = visitOp(in.op, LivenessOf{});
    switch (live.flow) {
      case Flow::Point:
        if (!needP[in.dst]) continue;
        needP[in.dst] = 0;
        needP[in.a] = 1;
        out.push_back(in);
        break;
      case Flow::Value:  // reads and writes dst only: dst stays needed
        if (!needV[in.dst]) continue;
        out.push_back(in);
        break;
      case Flow::ValuePoint:  // also reads the point register
        if (!needV[in.dst]) continue;
        needP[in.a] = 1;
        out.push_back(in);
        break;
      case Flow::Binary: {
        if (!needV[in.dst]) continue;
        // only in-place ones are rewritten; Prune::Never keeps both operands
        int winner = in.dst == in.a ? winnerOf(live.prune, iv[k], params + in.param) : 0;
        if (winner == 1) break;  // dst already holds a: drop the instruction and b
        if (winner == 2) {
          // dst = b: forward it with min(b, b), which also forwards b's material.
          Instr fwd = in;
          fwd.op = Op::Min;
          fwd.a = in.b;
          fwd.param = 0;
          needV[in.dst] = 0;
          needV[in.b] = 1;
          out.push_back(fwd);
          break;
        }
        needV[in.a] = 1;
        needV[in.b] = 1;
        out.push_back(in);
        break;
      }
      case Flow::Primitive:
        if (!needV[in.dst]) continue;
        needV[in.dst] = 0;
        needP[in.a] = 1;
        out.push_back(in);
        break;
    }
  }
  std::vector<Instr> forward(out.rbegin(), out.rend());
  if (stats) stats->instructionsAfter = forward.size();
  return program.withCode(std::move(forward));
}

}  // namespace sdfkit::eval

#include <tbb/parallel_for.h>

#include <map>

namespace sdfkit::eval {

LeafPrograms::LeafPrograms(const Program& program, const std::vector<std::array<int, 3>>& origins, double h, int margin)
    : program_(program), pruned_(origins.size()) {
  if (program.code().size() <= 24 || origins.empty()) {
    meanInstructions_ = double(program.code().size());
    return;
  }
  auto boxOf = [&](const std::array<int, 3>& o, int size) {
    return Aabb{Vec3(o[0] - margin, o[1] - margin, o[2] - margin) * h,
                Vec3(o[0] + size - 1 + margin, o[1] + size - 1 + margin, o[2] + size - 1 + margin) * h};
  };
  auto key = [](const std::array<int, 3>& o, int mask) { return std::array<int, 3>{o[0] & mask, o[1] & mask, o[2] & mask}; };
  // Level 1: 128^3 blocks; level 2: 32^3 blocks; level 3: leaves.
  std::map<std::array<int, 3>, size_t> blockIndex, subIndex;
  std::vector<std::array<int, 3>> blocks, subs;
  std::vector<size_t> subBlock, leafSub(origins.size());
  for (size_t i = 0; i < origins.size(); ++i) {
    auto b = key(origins[i], ~127);
    auto s = key(origins[i], ~31);
    if (!blockIndex.count(b)) blockIndex[b] = blocks.size(), blocks.push_back(b);
    if (!subIndex.count(s)) subIndex[s] = subs.size(), subs.push_back(s), subBlock.push_back(blockIndex[b]);
    leafSub[i] = subIndex[s];
  }
  std::vector<std::unique_ptr<Program>> bp(blocks.size()), sp(subs.size());
  sdfkit::core::parallelForIndex(size_t(0), blocks.size(), [&](size_t i) {
    LocalBounds lb(program);
    bp[i] = std::make_unique<Program>(pruneForBox(program, lb, boxOf(blocks[i], 128)));
  });
  sdfkit::core::parallelForIndex(size_t(0), subs.size(), [&](size_t i) {
    const Program& parent = *bp[subBlock[i]];
    LocalBounds lb(parent);
    sp[i] = std::make_unique<Program>(pruneForBox(parent, lb, boxOf(subs[i], 32)));
  });
  std::vector<size_t> sizes(origins.size());
  sdfkit::core::parallelForIndex(size_t(0), origins.size(), [&](size_t i) {
    const Program& parent = *sp[leafSub[i]];
    LocalBounds lb(parent);
    pruned_[i] = std::make_unique<Program>(pruneForBox(parent, lb, boxOf(origins[i], 8)));
    sizes[i] = pruned_[i]->code().size();
  });
  double sum = 0;
  for (size_t s : sizes) sum += double(s);
  meanInstructions_ = sum / double(origins.size());
}

}  // namespace sdfkit::eval
