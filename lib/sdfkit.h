#pragma once
// sdfkit: signed distance functions to sparse level sets, meshes and images.
// The umbrella header of the installed package: #include <sdfkit/sdfkit.h>, link sdfkit::sdfkit.
// docs/api.md shows the library calls.
#include "core/error.h"
#include "pipeline/check_job.h"
#include "pipeline/pipeline.h"
#include "pipeline/preview.h"
#include "pipeline/query_job.h"
#include "pipeline/render_job.h"
#include "pipeline/resources.h"
#include "pipeline/tiles.h"
#include "sdf/builder.h"
#include "sdf/scene_write.h"
