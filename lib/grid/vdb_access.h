#pragma once
// Internal bridge to the OpenVDB grid behind grid::LevelSet. Only translation units that
// already pay for OpenVDB's headers include this (grid/, mesh/vdb_mesher.cpp, tests).
#include <openvdb/openvdb.h>

#include "grid/level_set.h"

namespace sdfkit::grid {

struct LevelSet::Impl {
  openvdb::FloatGrid::Ptr grid;
};

inline openvdb::FloatGrid::ConstPtr vdbGrid(const LevelSet& ls) { return ls.impl()->grid; }
LevelSet wrapVdbGrid(openvdb::FloatGrid::Ptr grid);

}  // namespace sdfkit::grid
