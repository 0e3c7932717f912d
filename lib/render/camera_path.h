#pragma once
// Camera paths for sequences (docs/rendering.md, "Sequences"): an orbit around a point, or
// linear interpolation between key cameras.
#include <vector>

#include "render/camera.h"

namespace sdfkit::render {

/// Throws Error(InvalidInput) naming --orbit unless degreesPerFrame is in [-360, 360] (beyond a
/// turn per frame the angle only aliases; far beyond it, i * degrees overflows).
void checkOrbitDegrees(double degreesPerFrame);

/// `frames` cameras orbiting `centre` about the vertical (+y) axis through it: frame i is `start`
/// (eye and target) turned by i * degreesPerFrame degrees, counter-clockwise seen from above;
/// up and field of view are kept. Throws Error(InvalidInput) about "frames" when frames < 1, and
/// as checkOrbitDegrees.
std::vector<Camera> orbitCameras(const Camera& start, const Vec3& centre, double degreesPerFrame, int frames);

/// `frames` cameras along the keys: frame i sits at u = i (K - 1) / (frames - 1) on the keys
/// 0..K-1 and interpolates eye, target, up and field of view linearly between keys floor(u) and
/// floor(u) + 1 (one frame: the first key; one key: every frame). Throws Error(InvalidInput)
/// about "path" when there are no keys or an interpolated camera is invalid (it names the frame).
std::vector<Camera> interpolateCameras(const std::vector<Camera>& keys, int frames);

}  // namespace sdfkit::render
