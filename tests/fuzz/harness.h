#pragma once
// Fuzz harnesses: one function per input format, shared by the libFuzzer targets
// (fuzz_main.cpp, built with -DSDFKIT_FUZZ=ON and clang) and by the replay tool
// (replay_main.cpp, built with the normal suite), so every regression input runs through
// exactly the code the fuzzer ran.
//
// Contract checked by every harness: the reader either returns a result or throws
// sdfkit::Error with a one-line message of bounded length. Any other exception, a message
// longer than kMaxMessage or with a line break, a crash, a sanitizer report or a leak is a
// finding (the harness calls abort() so that libFuzzer and the replay test report it).
#include <cstddef>
#include <cstdint>
#include <string>

namespace sdfkit::fuzz {

/// The targets, named as their folders in tests/fuzz/regressions/: scene, glb, gltf, obj,
/// ply, stl, off, vdb.
const char* const kTargets[] = {"scene", "glb", "gltf", "obj", "ply", "stl", "off", "vdb"};

/// Longest error message a reader may produce for any input (a message that quotes a
/// whole file, or a megabyte of it, is a finding).
constexpr size_t kMaxMessage = 2000;

/// Runs one input through the target's reader. Returns 0; aborts on a finding.
/// Throws std::invalid_argument for an unknown target name.
int runTarget(const std::string& target, const uint8_t* data, size_t size);

}  // namespace sdfkit::fuzz
