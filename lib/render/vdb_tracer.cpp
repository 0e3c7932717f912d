// Ray tracing of OpenVDB level sets with tools::LevelSetRayIntersector (hierarchical DDA
// down the tree, then linear root finding between trilinear samples in the narrow band).
// The only translation unit of lib/render that includes OpenVDB headers.
#include <openvdb/math/Ray.h>
#include <openvdb/tools/Interpolation.h>
#include <openvdb/tools/RayIntersector.h>

#include <cmath>

#include "core/error.h"
#include "grid/vdb_access.h"
#include "render/detail.h"
#include "render/tracer.h"

namespace sdfkit::render {

namespace {

using GridT = openvdb::FloatGrid;

/// Per-thread counters of CountingLinearSearch (each tile runs on one thread from start to
/// end, and the driver reads them around each ray).
struct SearchCounts {
  uint64_t nodeTests = 0, voxelTests = 0, samples = 0;
};
thread_local SearchCounts tlsCounts;

/// openvdb::tools::LinearSearchImpl with counters: the same root finding (one linear
/// interpolation between the trilinear samples bracketing the zero crossing), plus the
/// number of DDA node and voxel tests (steps) and trilinear samples (field evaluations).
template <typename GridType, typename RealT = double>
class CountingLinearSearch {
 public:
  using RayT = openvdb::math::Ray<RealT>;
  using VecT = openvdb::math::Vec3<RealT>;
  using ValueT = typename GridType::ValueType;
  using StencilT = openvdb::math::BoxStencil<GridType>;

  CountingLinearSearch(const GridType& grid, const ValueT& isoValue = openvdb::zeroVal<ValueT>())
      : mStencil(grid),
        mIsoValue(isoValue),
        mMinValue(isoValue - ValueT(2 * grid.voxelSize()[0])),
        mMaxValue(isoValue + ValueT(2 * grid.voxelSize()[0])) {
    if (grid.empty()) OPENVDB_THROW(openvdb::RuntimeError, "CountingLinearSearch does not support empty grids");
    grid.tree().root().evalActiveBoundingBox(mBBox, /*visit individual voxels*/ false);
  }
  const ValueT& getIsoValue() const { return mIsoValue; }
  bool setIndexRay(const RayT& iRay) {
    mRay = iRay;
    return mRay.clip(mBBox);
  }
  bool setWorldRay(const RayT& wRay) {
    mRay = wRay.worldToIndex(mStencil.grid());
    return mRay.clip(mBBox);
  }
  void getIndexPos(VecT& xyz) const { xyz = mRay(mTime); }
  void getWorldPos(VecT& xyz) const { xyz = mStencil.grid().indexToWorld(mRay(mTime)); }
  void getWorldPosAndNml(VecT& xyz, VecT& nml) {
    getIndexPos(xyz);
    mStencil.moveTo(xyz);
    nml = mStencil.gradient(xyz);
    nml.normalize();
    xyz = mStencil.grid().indexToWorld(xyz);
  }
  RealT getIndexTime() const { return mTime; }
  RealT getWorldTime() const {
    return mTime * mStencil.grid().transform().baseMap()->applyJacobian(mRay.dir()).length();
  }

 private:
  void init(RealT t0) {
    mT[0] = t0;
    mV[0] = static_cast<ValueT>(interpValue(t0));
  }
  void setRange(RealT t0, RealT t1) { mRay.setTimes(t0, t1); }
  const RayT& ray() const { return mRay; }
  template <typename NodeT>
  bool hasNode(const openvdb::Coord& ijk) {
    ++tlsCounts.nodeTests;
    return mStencil.accessor().template probeConstNode<NodeT>(ijk) != nullptr;
  }
  bool operator()(const openvdb::Coord& ijk, RealT time) {
    ++tlsCounts.voxelTests;
    ValueT V;
    if (mStencil.accessor().probeValue(ijk, V) && V > mMinValue && V < mMaxValue) {
      mT[1] = time;
      mV[1] = static_cast<ValueT>(interpValue(time));
      if (openvdb::math::ZeroCrossing(mV[0], mV[1])) {
        mTime = mT[0] + (mT[1] - mT[0]) * mV[0] / (mV[0] - mV[1]);
        return true;
      }
      mT[0] = mT[1];
      mV[0] = mV[1];
    }
    return false;
  }
  RealT interpValue(RealT time) {
    ++tlsCounts.samples;
    const VecT pos = mRay(time);
    mStencil.moveTo(pos);
    return mStencil.interpolation(pos) - mIsoValue;
  }
  template <typename, int>
  friend struct openvdb::math::LevelSetHDDA;

  RayT mRay;
  StencilT mStencil;
  RealT mTime = 0;
  ValueT mV[2];
  RealT mT[2];
  const ValueT mIsoValue, mMinValue, mMaxValue;
  openvdb::math::CoordBBox mBBox;
};

using Intersector = openvdb::tools::LevelSetRayIntersector<GridT, CountingLinearSearch<GridT>>;
using RayD = openvdb::math::Ray<double>;

void initOpenVdbOnce() {
  static std::once_flag once;
  std::call_once(once, [] { openvdb::initialize(); });
}

std::unique_ptr<Intersector> makeIntersector(const grid::LevelSet& ls) {
  initOpenVdbOnce();
  openvdb::FloatGrid::ConstPtr g = grid::vdbGrid(ls);
  if (!g || g->activeVoxelCount() == 0) return nullptr;
  try {
    return std::make_unique<Intersector>(*g);
  } catch (const openvdb::Exception& e) {
    throw Error(ErrorKind::InvalidInput, std::string("cannot ray-trace this level set: ") + e.what());
  }
}

class VdbTileTracer : public detail::TileTracer {
 public:
  VdbTileTracer(const grid::LevelSet& ls, const Intersector* master, const eval::Program* materials,
                const FrameReuse* reuse = nullptr, const Aabb& bounds = Aabb{})
      : grid_(grid::vdbGrid(ls)),
        acc_(grid_->getConstAccessor()),
        sampler_(acc_, grid_->transform()),
        materials_(materials),
        reuse_(reuse),
        bounds_(bounds) {
    if (master) isect_ = std::make_unique<Intersector>(*master);  // per-tile copy: own accessors
    if (materials_) ws_ = std::make_unique<eval::Workspace>(materials_->workspace());
    far_ = 0.999 * double(grid_->background());
  }

  void trace(const std::vector<Ray>& rays, std::vector<detail::Primary>& out, detail::Counters& c) override {
    out.assign(rays.size(), detail::Primary{});
    normals_.clear();
    if (!isect_) return;
    for (size_t i = 0; i < rays.size(); ++i) {
      const Ray& r = rays[i];
      if (!(r.tMin <= r.tMax)) continue;
      SearchCounts before = tlsCounts;
      RayD wray(openvdb::Vec3d(r.origin.x, r.origin.y, r.origin.z),
                openvdb::Vec3d(r.direction.x, r.direction.y, r.direction.z), std::max(r.tMin, 1e-9), r.tMax);
      openvdb::Vec3d xyz, nml;
      double t = 0;
      bool hit = isect_->intersectsWS(wray, xyz, nml, t);
      const SearchCounts& after = tlsCounts;
      out[i].steps = int((after.nodeTests - before.nodeTests) + (after.voxelTests - before.voxelTests));
      c.traceEvaluations += after.samples - before.samples;
      if (hit) {
        out[i].hit = true;
        out[i].t = t;
        Vec3 n(nml.x(), nml.y(), nml.z());
        if (!(glm::length(n) > 0.5)) n = -r.direction;
        normals_.push_back(n);
      }
    }
  }

  void surface(const std::vector<Vec3>& points, const std::vector<Vec3>& dirs, const std::vector<detail::Primary>& hits,
               std::vector<detail::Surface>& out, detail::Counters& c) override {
    const size_t n = points.size();
    out.resize(n);
    c.shadingEvaluations += n;  // the normal's stencil gradient
    std::vector<eval::MaterialSample> mats(n);
    if (materials_ && n) {
      std::vector<double> xs(n), ys(n), zs(n), ds(n);
      for (size_t i = 0; i < n; ++i) {
        xs[i] = points[i].x; ys[i] = points[i].y; zs[i] = points[i].z;
      }
      materials_->evalMaterials(xs.data(), ys.data(), zs.data(), n, ds.data(), mats.data(), *ws_);
    }
    for (size_t i = 0; i < n; ++i) {
      out[i].normal = normals_[i];
      out[i].baseColor = mats[i].baseColor;
      out[i].metallic = mats[i].metallic;
      out[i].roughness = mats[i].roughness;
    }
  }

  void field(const double* x, const double* y, const double* z, size_t n, double* d) override {
    for (size_t i = 0; i < n; ++i) d[i] = double(sampler_.wsSample(openvdb::Vec3d(x[i], y[i], z[i])));
  }
  double farValue() const override { return far_; }
  double surfaceOffset() const override { return grid_->voxelSize()[0]; }

  // No sign change of the trilinear field on [t0, t1]: every cell the segment touches has its
  // corners within sqrt(3) voxels of a segment point, where the sampled program is positive when
  // its lower bound on the segment exceeds L sqrt(3) voxels (the grid holds the program's values,
  // the background of their sign beyond the band). Outside the bounds grown by two voxels the
  // field has no crossing, so the segment is clipped to them first.
  bool certifyClear(const Ray& r, double t0, double t1, detail::Counters& c, double* advance) override {
    *advance = 0.0;
    if (!reuse_ || !reuse_->certifier || !(reuse_->voxelSize > 0) || bounds_.empty() || !bounds_.finite()) return false;
    if (!cert_) cert_ = std::make_unique<eval::LocalBounds>(*reuse_->certifier);
    if (!cert_->complete()) return false;
    Ray clipped = r;
    clipped.tMin = t0;
    clipped.tMax = t1;
    if (!clipRay(clipped, bounds_.expanded(2.0 * reuse_->voxelSize))) return true;  // never near the model
    const double L = reuse_->certifier->lipschitz() > 0 ? reuse_->certifier->lipschitz() : 1.0;
    ++c.reuseQueries;
    const eval::LocalBound b =
        cert_->segment(r.origin + clipped.tMin * r.direction, r.origin + clipped.tMax * r.direction);
    return b.lo > L * clearance(r, t1);
  }
  double clearance(const Ray&, double) const override {
    return reuse_ && reuse_->voxelSize > 0 ? std::sqrt(3.0) * reuse_->voxelSize * 1.01 : 0.0;
  }

 private:
  openvdb::FloatGrid::ConstPtr grid_;
  openvdb::FloatGrid::ConstAccessor acc_;
  openvdb::tools::GridSampler<openvdb::FloatGrid::ConstAccessor, openvdb::tools::BoxSampler> sampler_;
  const eval::Program* materials_;
  std::unique_ptr<eval::Workspace> ws_;
  std::unique_ptr<Intersector> isect_;
  const FrameReuse* reuse_ = nullptr;
  Aabb bounds_;
  std::unique_ptr<eval::LocalBounds> cert_;
  std::vector<Vec3> normals_;
  double far_ = 0;
};

}  // namespace

RayHit traceLevelSet(const grid::LevelSet& levelSet, const Ray& ray) {
  std::unique_ptr<Intersector> master = makeIntersector(levelSet);
  if (!master) return RayHit{};
  VdbTileTracer tracer(levelSet, master.get(), nullptr);
  std::vector<detail::Primary> out;
  detail::Counters c;
  tracer.trace({ray}, out, c);
  return RayHit{out[0].hit, out[0].t, out[0].steps, false};
}

RenderResult renderLevelSet(const grid::LevelSet& levelSet, const SceneFrame& frame, const RenderOptions& options,
                            const eval::Program* materials) {
  return renderLevelSet(levelSet, frame, options, materials, FrameReuse{});
}

RenderResult renderLevelSet(const grid::LevelSet& levelSet, const SceneFrame& frame, const RenderOptions& options,
                            const eval::Program* materials, const FrameReuse& reuse) {
  if (!grid::vdbGrid(levelSet)) throw Error(ErrorKind::InvalidInput, "renderLevelSet: empty level set");
  std::unique_ptr<Intersector> master = makeIntersector(levelSet);
  detail::DriverSetup setup;
  Aabb b = frame.bounds;
  if (b.empty() || !b.finite()) {
    b = levelSet.activeBoundsWS();
    double bg = levelSet.background();
    if (!b.empty()) {
      Aabb shrunk{b.min + Vec3(bg), b.max - Vec3(bg)};
      if (!shrunk.empty()) b = shrunk;
    } else {
      b = Aabb{Vec3(-1.0), Vec3(1.0)};
    }
  }
  setup.clipBounds = Aabb::infinite();
  setup.sceneBounds = b;
  setup.maxDistance = frame.maxDistance;
  setup.clipRays = false;
  setup.reuse = &reuse;
  const Intersector* m = master.get();
  return detail::renderTiles(options, setup,
                             [&] { return std::make_unique<VdbTileTracer>(levelSet, m, materials, &reuse, b); });
}

}  // namespace sdfkit::render
